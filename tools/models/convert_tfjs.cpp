// Converts a TensorFlow.js graph model (NAME.json + weight shards) into a frozen TensorFlow
// GraphDef (NAME.pb) that OpenCV's cv::dnn::readNetFromTensorflow loads. The recipe is in
// shared/notes/perception-models.md: the JSON topology is a GraphDef in proto3 JSON form; Const
// nodes get their values from the shards (float16 dequantised); tfjs's fused convolutions are
// split into Conv2D / DepthwiseConv2dNative + BiasAdd + activation; DepthToSpace becomes a
// stride-2 transposed convolution with a 0/1 kernel; a Pad with several consumers is copied per
// consumer; the graph can be cut at named outputs (--outputs a,b) to drop what cv::dnn lacks.
// For a graph built for any input size (Robust Video Matting) the size is fixed at conversion:
// --shape gives a ResizeBilinear its output size, --replace NODE=OTHER feeds NODE's consumers
// from OTHER (a crop that is the identity at that size, a broadcast of a state fed at full size,
// a branch on a constant taken), and the paddings of a dilated convolution (SpaceToBatchND + conv
// + BatchToSpaceND) become constant zeros (the size must make them zero).
// Usage: convert_tfjs MODEL.json OUT.pb [--outputs NODE,NODE] [--shape NODE=H,W]... [--replace NODE=OTHER]...
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include "tensorflow_graph.pb.h"

namespace {

using tensorflow::AttrValue;
using tensorflow::GraphDef;
using tensorflow::NodeDef;

[[noreturn]] void fail(const std::string& what) {
  std::cerr << "convert_tfjs: " << what << "\n";
  std::exit(1);
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string dirOf(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

struct Weight {
  tensorflow::DataType dtype;
  std::string bytes;  // little-endian float32 or int32
};

// Reads the weight shards in manifest order; float16 and uint8-affine quantised values become float32.
std::map<std::string, Weight> readWeights(const nlohmann::json& manifest, const std::string& dir) {
  std::map<std::string, Weight> out;
  for (const auto& group : manifest) {
    std::string data;
    for (const auto& p : group.at("paths")) data += readFile(dir + "/" + p.get<std::string>());
    size_t offset = 0;
    for (const auto& w : group.at("weights")) {
      const std::string name = w.at("name"), dtype = w.at("dtype");
      size_t count = 1;
      for (const auto& d : w.at("shape")) count *= d.get<size_t>();
      Weight weight;
      std::string quant = w.contains("quantization") ? w["quantization"].at("dtype").get<std::string>() : "";
      const size_t elementSize = quant == "float16" ? 2 : quant == "uint8" ? 1 : quant == "uint16" ? 2 : dtype == "bool" ? 1 : 4;
      if (offset + count * elementSize > data.size()) fail(name + ": the weight shards end before this weight");
      const char* src = data.data() + offset;
      offset += count * elementSize;
      if (dtype == "float32") {
        weight.dtype = tensorflow::DT_FLOAT;
        std::vector<float> v(count);
        for (size_t i = 0; i < count; ++i) {
          if (quant == "float16") {
            std::uint16_t bits;
            std::memcpy(&bits, src + 2 * i, 2);
            v[i] = static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(bits)));
          } else if (quant == "uint8" || quant == "uint16") {
            const double scale = w["quantization"].at("scale"), minimum = w["quantization"].at("min");
            const unsigned q = quant == "uint8" ? static_cast<unsigned char>(src[i])
                                                : static_cast<unsigned>(reinterpret_cast<const std::uint16_t*>(src)[i]);
            v[i] = static_cast<float>(minimum + scale * q);
          } else {
            std::memcpy(&v[i], src + 4 * i, 4);
          }
        }
        weight.bytes.assign(reinterpret_cast<const char*>(v.data()), v.size() * 4);
      } else if (dtype == "int32") {
        if (!quant.empty()) fail(name + ": quantised int32 weights are not supported");
        weight.dtype = tensorflow::DT_INT32;
        weight.bytes.assign(src, count * 4);
      } else if (dtype == "bool") {  // one byte a value, as TF stores it
        weight.dtype = tensorflow::DT_BOOL;
        weight.bytes.assign(src, count);
      } else {
        fail(name + ": weight dtype " + dtype + " is not supported");
      }
      out[name] = std::move(weight);
    }
  }
  return out;
}

NodeDef* addNode(GraphDef& g, const std::string& name, const std::string& op, std::vector<std::string> inputs) {
  NodeDef* n = g.add_node();
  n->set_name(name);
  n->set_op(op);
  for (auto& i : inputs) n->add_input(i);
  (*n->mutable_attr())["T"].set_type(tensorflow::DT_FLOAT);
  return n;
}

NodeDef* addConst(GraphDef& g, const std::string& name, tensorflow::DataType dtype, const std::vector<int64_t>& shape,
                  const std::string& bytes) {
  NodeDef* n = g.add_node();
  n->set_name(name);
  n->set_op("Const");
  (*n->mutable_attr())["dtype"].set_type(dtype);
  auto* t = (*n->mutable_attr())["value"].mutable_tensor();
  t->set_dtype(dtype);
  for (auto d : shape) t->mutable_tensor_shape()->add_dim()->set_size(d);
  t->set_tensor_content(bytes);
  return n;
}

// _FusedConv2D / FusedDepthwiseConv2dNative -> base op + BiasAdd (+ Relu / Relu6), the last one
// keeping the original name so consumers need no rewiring.
void splitFusedOps(GraphDef& g) {
  GraphDef out;
  *out.mutable_versions() = g.versions();
  for (const NodeDef& n : g.node()) {
    const bool conv = n.op() == "_FusedConv2D", depthwise = n.op() == "FusedDepthwiseConv2dNative";
    if (!conv && !depthwise) {
      *out.add_node() = n;
      continue;
    }
    std::vector<std::string> fused;
    for (const auto& s : n.attr().at("fused_ops").list().s()) fused.push_back(s);
    if (fused.empty() || fused[0] != "BiasAdd" || fused.size() > 2 || n.input_size() != 3)
      fail(n.name() + ": fused ops other than BiasAdd[+activation] are not supported");
    NodeDef* base = addNode(out, n.name() + "/base", conv ? "Conv2D" : "DepthwiseConv2dNative", {n.input(0), n.input(1)});
    for (const char* key : {"strides", "padding", "data_format", "dilations", "explicit_paddings"})
      if (n.attr().count(key)) (*base->mutable_attr())[key] = n.attr().at(key);
    const bool activation = fused.size() == 2;
    NodeDef* bias = addNode(out, activation ? n.name() + "/bias" : n.name(), "BiasAdd", {base->name(), n.input(2)});
    (*bias->mutable_attr())["data_format"] = n.attr().at("data_format");
    if (activation) {
      if (fused[1] != "Relu" && fused[1] != "Relu6") fail(n.name() + ": fused activation " + fused[1] + " is not supported");
      addNode(out, n.name(), fused[1], {bias->name()});
    }
  }
  g = std::move(out);
}

// Output channels of a node, from the weights of the convolution it comes from (enough for the
// layers between a convolution and a DepthToSpace).
int64_t channelsOf(const GraphDef& g, const std::string& name) {
  for (const NodeDef& n : g.node()) {
    if (n.name() != name) continue;
    auto weightDims = [&](int input) {
      for (const NodeDef& w : g.node())
        if (w.name() == n.input(input)) return w.attr().at("value").tensor().tensor_shape();
      fail(n.name() + ": weights " + n.input(input) + " not found");
    };
    if (n.op() == "Conv2D") return weightDims(1).dim(3).size();
    if (n.op() == "DepthwiseConv2dNative") return weightDims(1).dim(2).size() * weightDims(1).dim(3).size();
    if (n.input_size() > 0) return channelsOf(g, n.input(0));
    break;
  }
  fail("cannot tell the channels of " + name);
}

// DepthToSpace (block b, NHWC, DCR order) = a stride-b transposed convolution whose b x b kernel
// routes input channel (i * b + j) * C + c to output channel c at offset (i, j).
void replaceDepthToSpace(GraphDef& g, const std::map<std::string, std::vector<int64_t>>& shapes) {
  GraphDef out;
  *out.mutable_versions() = g.versions();
  for (const NodeDef& n : g.node()) {
    if (n.op() != "DepthToSpace") {
      *out.add_node() = n;
      continue;
    }
    const int b = static_cast<int>(n.attr().at("block_size").i());
    auto it = shapes.find(n.name());
    if (it == shapes.end()) fail(n.name() + ": DepthToSpace needs its output size (--shape " + n.name() + "=H,W)");
    const int64_t inChannels = channelsOf(g, n.input(0)), c = inChannels / (b * b);
    const std::vector<int64_t> s = {1, it->second.at(0), it->second.at(1), c};  // N, H, W, C of the output
    std::vector<float> kernel(static_cast<size_t>(b * b * c * inChannels), 0.0f);  // [h][w][out][in]
    for (int i = 0; i < b; ++i)
      for (int j = 0; j < b; ++j)
        for (int64_t k = 0; k < c; ++k) kernel[((i * b + j) * c + k) * inChannels + (i * b + j) * c + k] = 1.0f;
    addConst(out, n.name() + "/kernel", tensorflow::DT_FLOAT, {b, b, c, inChannels},
             std::string(reinterpret_cast<const char*>(kernel.data()), kernel.size() * 4));
    const std::vector<int32_t> size(s.begin(), s.end());
    addConst(out, n.name() + "/size", tensorflow::DT_INT32, {4},
             std::string(reinterpret_cast<const char*>(size.data()), size.size() * 4));
    NodeDef* t = addNode(out, n.name(), "Conv2DBackpropInput", {n.name() + "/size", n.name() + "/kernel", n.input(0)});
    auto& a = *t->mutable_attr();
    for (int v : {1, b, b, 1}) a["strides"].mutable_list()->add_i(v);
    a["padding"].set_s("VALID");
    a["data_format"].set_s("NHWC");
  }
  g = std::move(out);
}

// cv::dnn wants every Pad to have one consumer: give each extra consumer its own copy.
void copySharedPads(GraphDef& g) {
  std::map<std::string, const NodeDef*> pads;
  for (const NodeDef& n : g.node())
    if (n.op() == "Pad") pads[n.name()] = &n;
  std::map<std::string, int> uses;
  std::vector<NodeDef> copies;
  for (NodeDef& n : *g.mutable_node())
    for (int k = 0; k < n.input_size(); ++k) {
      auto it = pads.find(n.input(k));
      if (it == pads.end()) continue;
      const int use = uses[n.input(k)]++;
      if (use == 0) continue;
      NodeDef copy = *it->second;
      copy.set_name(it->second->name() + "/copy" + std::to_string(use));
      n.set_input(k, copy.name());
      copies.push_back(copy);
    }
  for (auto& c : copies) *g.add_node() = c;
}

const NodeDef* findNode(const GraphDef& g, const std::string& name) {
  for (const NodeDef& n : g.node())
    if (n.name() == name) return &n;
  return nullptr;
}

// Every input that reads `from` (or its first output) reads `to` instead.
void rewire(GraphDef& g, const std::string& from, const std::string& to) {
  for (NodeDef& n : *g.mutable_node())
    for (int k = 0; k < n.input_size(); ++k)
      if (n.input(k) == from || n.input(k) == from + ":0") n.set_input(k, to);
}

// ResizeBilinear nodes named in `shapes` get a constant output size.
void fixResizeSizes(GraphDef& g, const std::map<std::string, std::vector<int64_t>>& shapes) {
  std::vector<std::pair<std::string, std::vector<int32_t>>> sizes;
  for (NodeDef& n : *g.mutable_node()) {
    if (n.op() != "ResizeBilinear" && n.op() != "ResizeNearestNeighbor") continue;
    auto it = shapes.find(n.name());
    if (it == shapes.end()) continue;
    if (it->second.size() != 2) fail(n.name() + ": --shape wants H,W");
    n.set_input(1, n.name() + "/fixed_size");
    sizes.push_back({n.name() + "/fixed_size", {static_cast<int32_t>(it->second[0]), static_cast<int32_t>(it->second[1])}});
  }
  for (const auto& [name, v] : sizes)
    addConst(g, name, tensorflow::DT_INT32, {2}, std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4));
}

// SpaceToBatchND -> Conv2D / DepthwiseConv2dNative -> BatchToSpaceND is how TF writes a dilated
// convolution, and cv::dnn reads it as one when the paddings and crops are constants. A graph for
// any size computes them from the input's shape; at a size where the padded input divides by the
// block they are zero, and become constant zeros.
void zeroDilationPaddings(GraphDef& g) {
  const std::vector<int32_t> zeros(4, 0);
  const int before = g.node_size();  // the constants added below are not looked at
  for (int i = 0; i < before; ++i) {
    NodeDef* n = g.mutable_node(i);
    if ((n->op() != "SpaceToBatchND" && n->op() != "BatchToSpaceND") || n->input_size() != 3) continue;
    n->set_input(2, n->name() + "/zero_paddings");
    addConst(g, n->name() + "/zero_paddings", tensorflow::DT_INT32, {2, 2}, std::string(reinterpret_cast<const char*>(zeros.data()), 16));
  }
}

// cv::dnn runs no control flow: control inputs ("^node") and NoOps go.
void dropControlInputs(GraphDef& g) {
  GraphDef out;
  *out.mutable_versions() = g.versions();
  for (const NodeDef& n : g.node()) {
    if (n.op() == "NoOp") continue;
    NodeDef* copy = out.add_node();
    *copy = n;
    copy->clear_input();
    for (const auto& i : n.input())
      if (i.empty() || i[0] != '^') copy->add_input(i);
  }
  g = std::move(out);
}

// Sub(constant, x) -> Mul(x, -1) + constant: cv::dnn takes a constant only as the second operand.
void flipConstantMinuends(GraphDef& g) {
  const float minusOne = -1.0f;
  const int before = g.node_size();
  for (int i = 0; i < before; ++i) {
    NodeDef* n = g.mutable_node(i);
    if (n->op() != "Sub" || n->input_size() != 2) continue;
    const NodeDef* a = findNode(g, n->input(0));
    if (!a || a->op() != "Const") continue;
    const std::string constant = n->input(0), x = n->input(1), name = n->name();
    addConst(g, name + "/minus_one", tensorflow::DT_FLOAT, {}, std::string(reinterpret_cast<const char*>(&minusOne), 4));
    addNode(g, name + "/negated", "Mul", {x, name + "/minus_one"});
    n->set_op("AddV2");
    n->set_input(0, name + "/negated");
    n->set_input(1, constant);
  }
}

// One-value int32 constants keep their value in int_val: cv::dnn reads a Split's axis from there.
void scalarsAsValues(GraphDef& g) {
  for (NodeDef& n : *g.mutable_node()) {
    if (n.op() != "Const") continue;
    auto* t = (*n.mutable_attr())["value"].mutable_tensor();
    if (t->dtype() != tensorflow::DT_INT32 || t->tensor_content().size() != 4) continue;
    int32_t v;
    std::memcpy(&v, t->tensor_content().data(), 4);
    t->clear_tensor_content();
    t->add_int_val(v);
  }
}

// Keeps only the nodes the given outputs depend on.
void cutAt(GraphDef& g, const std::vector<std::string>& outputs) {
  std::map<std::string, const NodeDef*> byName;
  for (const NodeDef& n : g.node()) byName[n.name()] = &n;
  std::set<std::string> keep;
  std::vector<std::string> todo = outputs;
  while (!todo.empty()) {
    std::string name = todo.back();
    todo.pop_back();
    const auto colon = name.find(':');
    if (colon != std::string::npos) name = name.substr(0, colon);
    if (!name.empty() && name[0] == '^') name = name.substr(1);
    if (!keep.insert(name).second) continue;
    auto it = byName.find(name);
    if (it == byName.end()) fail("output or input " + name + " is not a node of the graph");
    for (const auto& i : it->second->input()) todo.push_back(i);
  }
  GraphDef out;
  *out.mutable_versions() = g.versions();
  for (const NodeDef& n : g.node())
    if (keep.count(n.name())) *out.add_node() = n;
  g = std::move(out);
}

std::vector<std::string> splitList(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) fail("usage: convert_tfjs MODEL.json OUT.pb [--outputs NODE,...] [--shape NODE=H,W]... [--replace NODE=OTHER]...");
  const std::string jsonPath = argv[1], outPath = argv[2];
  std::vector<std::string> outputs;
  std::map<std::string, std::vector<int64_t>> shapes;
  std::vector<std::pair<std::string, std::string>> replacements;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--outputs") {
      outputs = splitList(value, ',');
    } else if (flag == "--shape") {
      const auto eq = value.find('=');
      if (eq == std::string::npos) fail("--shape wants NODE=H,W");
      for (const auto& d : splitList(value.substr(eq + 1), ',')) shapes[value.substr(0, eq)].push_back(std::stoll(d));
    } else if (flag == "--replace") {
      const auto eq = value.find('=');
      if (eq == std::string::npos) fail("--replace wants NODE=OTHER");
      replacements.push_back({value.substr(0, eq), value.substr(eq + 1)});
    } else {
      fail("unknown option " + flag);
    }
  }
  nlohmann::json model;
  try {
    model = nlohmann::json::parse(readFile(jsonPath));
  } catch (const nlohmann::json::exception& e) {
    fail(jsonPath + ": not JSON: " + e.what());
  }
  if (!model.contains("modelTopology") || !model.contains("weightsManifest")) fail(jsonPath + ": not a tfjs graph model");
  GraphDef graph;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = true;
  const auto status = google::protobuf::util::JsonStringToMessage(model["modelTopology"].dump(), &graph, options);
  if (!status.ok()) fail(jsonPath + ": modelTopology is not a GraphDef: " + status.ToString());

  const auto weights = readWeights(model["weightsManifest"], dirOf(jsonPath));
  int filled = 0;
  for (NodeDef& n : *graph.mutable_node()) {
    n.clear_device();
    if (n.op() != "Const") continue;
    auto it = weights.find(n.name());
    if (it == weights.end()) continue;
    auto* t = (*n.mutable_attr())["value"].mutable_tensor();
    if (t->dtype() != it->second.dtype) fail(n.name() + ": the manifest's dtype differs from the graph's");
    t->set_tensor_content(it->second.bytes);
    ++filled;
  }
  splitFusedOps(graph);
  replaceDepthToSpace(graph, shapes);
  fixResizeSizes(graph, shapes);
  for (const auto& [from, to] : replacements) {
    if (!findNode(graph, from)) fail("--replace: " + from + " is not a node of the graph");
    rewire(graph, from, to);
  }
  zeroDilationPaddings(graph);
  dropControlInputs(graph);
  flipConstantMinuends(graph);
  if (!outputs.empty()) cutAt(graph, outputs);
  copySharedPads(graph);
  scalarsAsValues(graph);

  std::ofstream out(outPath, std::ios::binary);
  if (!out || !graph.SerializeToOstream(&out)) fail(outPath + ": cannot write");
  std::cout << "convert_tfjs: " << outPath << ": " << graph.node_size() << " nodes, " << filled << " constants from "
            << weights.size() << " weights\n";
  return 0;
}
