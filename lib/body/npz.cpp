#include "body/npz.h"

#include <zip.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numeric>

#include "common/error.h"

namespace at {

std::size_t NpyArray::size() const {
  return std::accumulate(shape.begin(), shape.end(), std::size_t{1}, std::multiplies<>());
}

namespace {
constexpr std::size_t kMaxElements = std::size_t(1) << 31;

}  // namespace

NpyArray parseNpy(const std::string& bytes, const std::string& where) {
  auto fail = [&](const std::string& what) { return InputError(where, 0, what); };
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0) throw fail("not a .npy array");
  const int major = static_cast<unsigned char>(bytes[6]);
  std::size_t headerLen, offset;
  if (major == 1) {
    headerLen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw fail("truncated .npy header");
    headerLen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8) |
                (static_cast<std::size_t>(static_cast<unsigned char>(bytes[10])) << 16) |
                (static_cast<std::size_t>(static_cast<unsigned char>(bytes[11])) << 24);
    offset = 12;
  } else {
    throw fail("unsupported .npy version " + std::to_string(major));
  }
  if (offset + headerLen > bytes.size()) throw fail("truncated .npy header");
  const std::string header = bytes.substr(offset, headerLen);
  auto field = [&](const std::string& key) {
    const auto k = header.find("'" + key + "'");
    if (k == std::string::npos) throw fail("the .npy header has no '" + key + "'");
    return header.substr(header.find(':', k) + 1);
  };
  std::string descr = field("descr");
  descr = descr.substr(descr.find('\'') + 1);
  descr = descr.substr(0, descr.find('\''));
  const bool fortran = field("fortran_order").find("True") < field("fortran_order").find(',');
  std::string shapeText = field("shape");
  shapeText = shapeText.substr(shapeText.find('(') + 1, shapeText.find(')') - shapeText.find('(') - 1);
  NpyArray a;
  std::size_t pos = 0;
  while (pos < shapeText.size()) {
    while (pos < shapeText.size() && (shapeText[pos] == ' ' || shapeText[pos] == ',')) ++pos;
    if (pos >= shapeText.size()) break;
    std::size_t end = pos;
    while (end < shapeText.size() && std::isdigit(static_cast<unsigned char>(shapeText[end]))) ++end;
    if (end == pos) throw fail("bad shape in the .npy header");
    if (end - pos > 12) throw fail("absurd dimension in the .npy header");
    a.shape.push_back(std::stoull(shapeText.substr(pos, end - pos)));
    pos = end;
  }
  std::size_t n = 1;
  for (auto d : a.shape) {
    if (d != 0 && n > kMaxElements / d) throw fail("array too large");
    n *= d;
  }
  if (descr.size() < 3 || (descr[0] != '<' && descr[0] != '|' && descr[0] != '=')) throw fail("unsupported dtype '" + descr + "' (little-endian only)");
  const char kind = descr[1];
  const std::string widthText = descr.substr(2);
  if (widthText.empty() || widthText.size() > 2 || !std::all_of(widthText.begin(), widthText.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
    throw fail("unsupported dtype '" + descr + "'");
  const std::size_t width = std::stoul(widthText);
  const std::size_t dataStart = offset + headerLen;
  if (width == 0 || width > 8 || (bytes.size() - dataStart) / width < n) throw fail("array data shorter than its shape");
  a.values.resize(n);
  const char* d = bytes.data() + dataStart;
  for (std::size_t i = 0; i < n; ++i, d += width) {
    double v;
    if (kind == 'f' && width == 8) { double x; std::memcpy(&x, d, 8); v = x; }
    else if (kind == 'f' && width == 4) { float x; std::memcpy(&x, d, 4); v = x; }
    else if (kind == 'i' && width == 8) { std::int64_t x; std::memcpy(&x, d, 8); v = static_cast<double>(x); }
    else if (kind == 'i' && width == 4) { std::int32_t x; std::memcpy(&x, d, 4); v = x; }
    else if (kind == 'u' && width == 8) { std::uint64_t x; std::memcpy(&x, d, 8); v = static_cast<double>(x); }
    else if (kind == 'u' && width == 4) { std::uint32_t x; std::memcpy(&x, d, 4); v = x; }
    else if ((kind == 'u' || kind == 'b') && width == 1) { v = static_cast<unsigned char>(*d); }
    else throw fail("unsupported dtype '" + descr + "'");
    a.values[i] = v;
  }
  if (fortran && a.shape.size() == 2) {
    std::vector<double> c(n);
    const std::size_t r = a.shape[0], k = a.shape[1];
    for (std::size_t i = 0; i < r; ++i)
      for (std::size_t j = 0; j < k; ++j) c[i * k + j] = a.values[j * r + i];
    a.values = std::move(c);
  } else if (fortran && a.shape.size() > 2) {
    throw fail("Fortran-order arrays of more than 2 dimensions are not supported");
  }
  return a;
}

namespace {
struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};
}  // namespace

std::map<std::string, NpyArray> readNpz(const std::string& path) {
  int err = 0;
  std::unique_ptr<zip_t, ZipCloser> z(zip_open(path.c_str(), ZIP_RDONLY, &err));
  if (!z) {
    zip_error_t e;
    zip_error_init_with_code(&e, err);
    const std::string what = zip_error_strerror(&e);
    zip_error_fini(&e);
    throw InputError(path, 0, "cannot open as .npz: " + what);
  }
  std::map<std::string, NpyArray> out;
  const zip_int64_t entries = zip_get_num_entries(z.get(), 0);
  for (zip_int64_t i = 0; i < entries; ++i) {
    zip_stat_t st;
    if (zip_stat_index(z.get(), i, 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE) || !(st.valid & ZIP_STAT_NAME)) continue;
    std::string name = st.name;
    if (name.size() < 5 || name.compare(name.size() - 4, 4, ".npy") != 0) continue;
    if (st.size > (std::uint64_t(1) << 34)) throw InputError(path, 0, name + ": entry too large");
    std::string bytes(st.size, '\0');
    zip_file_t* f = zip_fopen_index(z.get(), i, 0);
    if (!f) throw InputError(path, 0, name + ": cannot read the entry");
    const zip_int64_t got = zip_fread(f, bytes.data(), st.size);
    zip_fclose(f);
    if (got < 0 || static_cast<zip_uint64_t>(got) != st.size) throw InputError(path, 0, name + ": short read");
    out[name.substr(0, name.size() - 4)] = parseNpy(bytes, path + ":" + name);
  }
  return out;
}

void writeNpz(const std::string& path, const std::map<std::string, NpyArray>& arrays) {
  int err = 0;
  zip_t* z = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  if (!z) throw InputError(path, 0, "cannot create the file");
  std::vector<std::string> buffers;  // libzip reads them at zip_close
  buffers.reserve(arrays.size());
  for (const auto& [name, a] : arrays) {
    std::string shape = "(";
    for (auto d : a.shape) shape += std::to_string(d) + ", ";
    if (a.shape.size() > 1) shape.erase(shape.size() - 2);
    else if (a.shape.size() == 1) shape.erase(shape.size() - 1);
    shape += ")";
    std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }";
    while ((10 + header.size() + 1) % 64 != 0) header += ' ';
    header += '\n';
    std::string bytes = "\x93NUMPY\x01";
    bytes += '\0';
    bytes += static_cast<char>(header.size() & 0xff);
    bytes += static_cast<char>(header.size() >> 8);
    bytes += header;
    bytes.append(reinterpret_cast<const char*>(a.values.data()), a.values.size() * sizeof(double));
    buffers.push_back(std::move(bytes));
    zip_source_t* src = zip_source_buffer(z, buffers.back().data(), buffers.back().size(), 0);
    if (!src || zip_file_add(z, (name + ".npy").c_str(), src, ZIP_FL_OVERWRITE) < 0) {
      if (src) zip_source_free(src);
      zip_discard(z);
      throw InputError(path, 0, "cannot add " + name);
    }
  }
  if (zip_close(z) != 0) {
    zip_discard(z);
    throw InputError(path, 0, "cannot write the file");
  }
}

}  // namespace at
