#include "body/model_file.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "body/smpl_npz.h"
#include "common/error.h"

namespace at {

namespace {
constexpr char kMagic[8] = {'A', 'T', 'B', 'O', 'D', 'Y', '1', '\n'};
constexpr std::uint32_t kMaxCount = 1u << 26;

class Writer {
 public:
  template <typename T>
  void pod(const T& v) {
    out_.write(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void u32(std::size_t v) { pod(static_cast<std::uint32_t>(v)); }
  void str(const std::string& s) {
    u32(s.size());
    out_.write(s.data(), static_cast<std::streamsize>(s.size()));
  }
  template <typename T>
  void array(const T* data, std::size_t n) {
    out_.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(n * sizeof(T)));
  }
  std::string bytes() const { return out_.str(); }

 private:
  std::ostringstream out_;
};

// Reads straight from the file into the model's arrays (no intermediate copy of the file).
class Reader {
 public:
  Reader(std::istream& in, std::size_t size, std::string source) : in_(in), size_(size), source_(std::move(source)) {}
  template <typename T>
  T pod() {
    T v;
    array(&v, 1);
    return v;
  }
  // An element count; each element takes at least `minBytes`, so a count the rest of the file
  // cannot hold is refused before anything is allocated.
  std::uint32_t count(std::size_t minBytes = 1) {
    const auto n = pod<std::uint32_t>();
    if (n > kMaxCount || n > (size_ - pos_) / std::max<std::size_t>(1, minBytes))
      fail("element count " + std::to_string(n) + " does not fit the file");
    return n;
  }
  std::string str() {
    const auto n = count();
    std::string s(n, '\0');
    array(s.data(), n);
    return s;
  }
  template <typename T>
  void array(T* out, std::size_t n) {
    if (n > (size_ - pos_) / sizeof(T)) fail("file ends early");
    if (n > 0 && !in_.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n * sizeof(T)))) fail("read error");
    pos_ += n * sizeof(T);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source_, 0, what + " at byte " + std::to_string(pos_) + " (corrupt or truncated model file)");
  }
  bool done() const { return pos_ == size_; }
  void expectBytes(std::size_t n) const {
    if (n > size_ - pos_) fail("file ends early");
  }

 private:
  std::istream& in_;
  std::size_t size_;
  std::size_t pos_ = 0;
  std::string source_;
};
}  // namespace

void saveBodyModel(const BodyModel& m, const std::string& path) {
  Writer w;
  w.array(kMagic, sizeof kMagic);
  w.str(m.name);
  w.u32(m.skinVertices);
  w.u32(m.templateVertices.rows());
  w.array(m.templateVertices.data(), m.templateVertices.size());
  w.u32(m.shapeParameters.size());
  for (const auto& p : m.shapeParameters) {
    w.str(p.name);
    w.pod(p.minimum);
    w.pod(p.maximum);
    w.pod(p.fallback);
    w.str(p.description);
  }
  w.u32(m.shapeDirections.size());
  for (const auto& d : m.shapeDirections) {
    w.u32(d.vertex.size());
    w.array(d.vertex.data(), d.vertex.size());
    w.array(d.offset.data(), d.offset.size());
    w.u32(d.factorSets.size());
    for (const auto& set : d.factorSets) {
      w.u32(set.size());
      for (const auto& t : set) w.str(t);
    }
    w.pod(static_cast<std::int32_t>(d.linear));
  }
  w.u32(m.poseDirections.rows());
  w.u32(m.poseDirections.cols());
  w.array(m.poseDirections.data(), m.poseDirections.size());
  w.u32(m.skinWeights.size());
  for (const auto& sw : m.skinWeights)
    for (const auto& s : sw) {
      w.pod(static_cast<std::int32_t>(s.joint));
      w.pod(s.weight);
    }
  for (int j = 0; j < kBodyJoints; ++j) {
    w.u32(m.jointRegressor[j].size());
    for (const auto& [i, wt] : m.jointRegressor[j]) {
      w.pod(static_cast<std::int32_t>(i));
      w.pod(wt);
    }
    w.pod(static_cast<std::int32_t>(m.parents[j]));
  }
  w.u32(m.triangles.size());
  w.array(m.triangles.data(), m.triangles.size());
  w.u32(m.uvs.size());
  w.array(m.uvVertexSource.data(), m.uvVertexSource.size());
  w.array(m.uvs.data(), m.uvs.size());
  w.u32(m.uvTriangles.size());
  w.array(m.uvTriangles.data(), m.uvTriangles.size());
  w.u32(m.parts.size());
  w.array(m.parts.data(), m.parts.size());
  const std::string bytes = w.bytes();
  std::ofstream out(path, std::ios::binary);
  if (!out || !out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())))
    throw InputError(path, 0, "cannot write the model file");
}

BodyModel loadBodyModel(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(path, 0, "cannot open the body model (build it with: actiontransfer model build)");
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  return loadBodyModel(in, size, path);
}

BodyModel loadBodyModel(std::istream& in, std::size_t size, const std::string& path) {
  Reader r(in, size, path);
  char magic[sizeof kMagic];
  r.array(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) r.fail("not an actiontransfer body model");
  BodyModel m;
  m.name = r.str();
  m.skinVertices = static_cast<int>(r.count(0));
  const auto nv = r.count(12);
  m.templateVertices.resize(nv, 3);
  r.array(m.templateVertices.data(), m.templateVertices.size());
  m.shapeParameters.resize(r.count(32));
  for (auto& p : m.shapeParameters) {
    p.name = r.str();
    p.minimum = r.pod<double>();
    p.maximum = r.pod<double>();
    p.fallback = r.pod<double>();
    p.description = r.str();
  }
  m.shapeDirections.resize(r.count(12));
  for (auto& d : m.shapeDirections) {
    const auto n = r.count(16);
    d.vertex.resize(n);
    d.offset.resize(n);
    r.array(d.vertex.data(), n);
    r.array(d.offset.data(), n);
    d.factorSets.resize(r.count(4));
    for (auto& set : d.factorSets) {
      set.resize(r.count(4));
      for (auto& t : set) t = r.str();
    }
    d.linear = r.pod<std::int32_t>();
  }
  const auto rows = r.count(0), cols = r.count(0);
  if (rows != 0 && cols > (std::size_t(kMaxCount) / rows)) r.fail("pose blend shapes too large");
  r.expectBytes(static_cast<std::size_t>(rows) * cols * sizeof(float));
  m.poseDirections.resize(rows, cols);
  r.array(m.poseDirections.data(), m.poseDirections.size());
  m.skinWeights.resize(r.count(32));
  for (auto& sw : m.skinWeights)
    for (auto& s : sw) {
      s.joint = r.pod<std::int32_t>();
      s.weight = r.pod<float>();
    }
  for (int j = 0; j < kBodyJoints; ++j) {
    m.jointRegressor[j].resize(r.count(8));
    for (auto& [i, wt] : m.jointRegressor[j]) {
      i = r.pod<std::int32_t>();
      wt = r.pod<float>();
    }
    m.parents[j] = r.pod<std::int32_t>();
  }
  m.triangles.resize(r.count(12));
  r.array(m.triangles.data(), m.triangles.size());
  const auto nuv = r.count(12);
  m.uvVertexSource.resize(nuv);
  m.uvs.resize(nuv);
  r.array(m.uvVertexSource.data(), nuv);
  r.array(m.uvs.data(), nuv);
  m.uvTriangles.resize(r.count(12));
  r.array(m.uvTriangles.data(), m.uvTriangles.size());
  m.parts.resize(r.count(1));
  r.array(m.parts.data(), m.parts.size());
  for (auto p : m.parts)
    if (static_cast<int>(p) >= static_cast<int>(BodyPart::Count)) r.fail("bad body part label");
  if (!r.done()) r.fail("trailing bytes");
  validateBodyModel(m, path);
  return m;
}

}  // namespace at

namespace at {
BodyModel loadAnyBodyModel(const std::string& path) {
  if (path.size() > 4 && path.compare(path.size() - 4, 4, ".npz") == 0) return loadSmplNpz(path);
  return loadBodyModel(path);
}
}  // namespace at
