#include "evaluator/policy_export.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string_view>

#include "common/errors.h"
#include "common/format.h"
#include "common/policy/network_proto.h"
#include "onnx.pb.h"

namespace attractor {
namespace {

// One dense layer's place in the network's flat parameters (W out x in,
// column-major, then b).
struct LayerView {
  const Scalar* w;
  const Scalar* b;
  int in, out;
  // W row-major (out x in), as ONNX and C take it.
  std::vector<float> RowMajorW() const {
    std::vector<float> v;
    v.reserve(static_cast<size_t>(in) * out);
    for (int i = 0; i < out; ++i)
      for (int j = 0; j < in; ++j) v.push_back(w[static_cast<size_t>(j) * out + i]);
    return v;
  }
};

std::vector<LayerView> Layers(const Mlp& net) {
  std::vector<LayerView> layers;
  const Scalar* p = net.params().data();
  for (size_t l = 0; l + 1 < net.sizes().size(); ++l) {
    const int in = net.sizes()[l], out = net.sizes()[l + 1];
    layers.push_back({p, p + static_cast<size_t>(in) * out, in, out});
    p += static_cast<size_t>(in) * out + out;
  }
  return layers;
}

// Throws InputError unless policy meets PolicyExport's requirements.
void Check(const PolicyExport& policy) {
  if (policy.network.output_activation() != Activation::kTanh)
    throw InputError("policy file '" + policy.source + "': output activation '" +
                     ActivationName(policy.network.output_activation()) + "', expected 'tanh'");
  if (static_cast<int>(policy.domain.size()) != policy.network.input_size())
    throw InputError("policy file '" + policy.source + "' takes " +
                     std::to_string(policy.network.input_size()) +
                     " observations, the domain has " + std::to_string(policy.domain.size()));
  for (const Interval& c : policy.domain)
    if (!(c.lo < c.hi) || !std::isfinite(c.hi - c.lo))
      throw InputError("domain of " + c.name + " is not a finite interval lo < hi");
  if (!std::isfinite(policy.bound) || policy.bound <= 0)
    throw InputError("export bound must be finite and > 0, got " + Fmt("%g", policy.bound));
}

// The scaling s' = scale * s + offset of ObservationScaler, as floats.
std::vector<float> Scale(const Domain& domain) {
  std::vector<float> v;
  for (const Interval& c : domain) v.push_back(static_cast<float>(2.0 / (c.hi - c.lo)));
  return v;
}
std::vector<float> Offset(const Domain& domain) {
  std::vector<float> v;
  for (const Interval& c : domain)
    v.push_back(static_cast<float>(-2.0 * c.lo / (c.hi - c.lo) - 1.0));
  return v;
}

// "x,v,phi"
std::string ObservationNames(const Domain& domain) {
  std::string names;
  for (const Interval& c : domain) names += (names.empty() ? "" : ",") + c.name;
  return names;
}

// "x in [-10, 10], v in [-15, 15], phi in [0, 6.283185307179586]"
std::string DomainText(const Domain& domain) {
  std::string text;
  for (const Interval& c : domain)
    text += (text.empty() ? "" : ", ") + c.name + " in [" + ShortestNumber(c.lo) + ", " +
            ShortestNumber(c.hi) + "]";
  return text;
}

std::string Description(const PolicyExport& p) {
  return "attractor-selection policy of system " + p.system + " (" + p.source +
         "): action = clip(F * tanh(MLP(scale * obs + offset)), -F, F), F = " +
         ShortestNumber(p.bound) + ", obs = [" + ObservationNames(p.domain) +
         "] scaled to [-1, 1] from " + DomainText(p.domain) + ", MLP " +
         network_params::SizesText(p.network.sizes()) + " with ReLU hidden layers";
}

// ---- ONNX -------------------------------------------------------------------

onnx::TensorProto* AddInitializer(onnx::GraphProto* graph, const std::string& name,
                                  const std::vector<int64_t>& dims,
                                  const std::vector<float>& values) {
  onnx::TensorProto* t = graph->add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->add_dims(d);
  t->mutable_float_data()->Add(values.begin(), values.end());
  return t;
}

onnx::NodeProto* AddNode(onnx::GraphProto* graph, const std::string& op,
                         const std::vector<std::string>& inputs, const std::string& output) {
  onnx::NodeProto* n = graph->add_node();
  n->set_op_type(op);
  n->set_name(output);
  for (const std::string& in : inputs) n->add_input(in);
  n->add_output(output);
  return n;
}

// A float32 [N, width] graph input or output.
void SetBatchType(onnx::ValueInfoProto* v, const std::string& name, int width) {
  v->set_name(name);
  onnx::TypeProto::Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  t->mutable_shape()->add_dim()->set_dim_param("N");
  t->mutable_shape()->add_dim()->set_dim_value(width);
}

void AddMetadata(onnx::ModelProto* model, const std::string& key, const std::string& value) {
  onnx::StringStringEntryProto* e = model->add_metadata_props();
  e->set_key(key);
  e->set_value(value);
}

// ---- C ----------------------------------------------------------------------

// A float literal that reads back as exactly v ("0.5f", "-3.0e-05f" style).
std::string CFloat(float v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

// "{a, b, ...}" with line breaks, indented.
std::string CFloats(const std::vector<float>& values) {
  std::string s = "{";
  for (size_t i = 0; i < values.size(); ++i) {
    s += i == 0 ? "" : (i % 8 == 0 ? ",\n    " : ", ");
    s += CFloat(values[i]);
  }
  return s + "}";
}

// Text safe inside a C block comment.
std::string CommentSafe(std::string s) {
  for (size_t at = s.find("*/"); at != std::string::npos; at = s.find("*/", at)) s[at + 1] = ' ';
  return s;
}

}  // namespace

std::string OnnxModel(const PolicyExport& policy) {
  Check(policy);
  onnx::ModelProto model;
  // Opset 10 (IR version 5): the last whose Clip takes min and max as
  // attributes, the only form OpenCV 4.6's ONNX importer reads.
  model.set_ir_version(5);
  model.set_producer_name("attractor-evaluator");
  model.set_doc_string(Description(policy));
  onnx::OperatorSetIdProto* opset = model.add_opset_import();
  opset->set_domain("");
  opset->set_version(10);
  AddMetadata(&model, "system", policy.system);
  AddMetadata(&model, "bound", ShortestNumber(policy.bound));
  AddMetadata(&model, "observations", ObservationNames(policy.domain));
  AddMetadata(&model, "layer_sizes", network_params::SizesText(policy.network.sizes()));
  AddMetadata(&model, "source", policy.source);

  onnx::GraphProto* graph = model.mutable_graph();
  graph->set_name("attractor_policy");
  const int obs_dim = policy.network.input_size();
  SetBatchType(graph->add_input(), "obs", obs_dim);
  SetBatchType(graph->add_output(), "action", policy.network.output_size());

  // Scaling to [-1, 1].
  AddInitializer(graph, "scale", {obs_dim}, Scale(policy.domain));
  AddInitializer(graph, "offset", {obs_dim}, Offset(policy.domain));
  AddNode(graph, "Mul", {"obs", "scale"}, "obs_times_scale");
  std::string x = AddNode(graph, "Add", {"obs_times_scale", "offset"}, "scaled_obs")->output(0);

  // Gemm (x W^T + b) per layer, Relu after the hidden ones, Tanh at the end.
  const std::vector<LayerView> layers = Layers(policy.network);
  for (size_t l = 0; l < layers.size(); ++l) {
    const LayerView& L = layers[l];
    const std::string id = std::to_string(l);
    AddInitializer(graph, "W" + id, {L.out, L.in}, L.RowMajorW());
    AddInitializer(graph, "b" + id, {L.out}, std::vector<float>(L.b, L.b + L.out));
    onnx::NodeProto* gemm = AddNode(graph, "Gemm", {x, "W" + id, "b" + id}, "z" + id);
    onnx::AttributeProto* trans_b = gemm->add_attribute();
    trans_b->set_name("transB");
    trans_b->set_type(onnx::AttributeProto::INT);
    trans_b->set_i(1);
    const bool last = l + 1 == layers.size();
    x = AddNode(graph, last ? "Tanh" : "Relu", {"z" + id}, last ? "y" : "h" + id)->output(0);
  }

  // Times the bound, clipped to [-bound, bound] (Clip-6: min and max are
  // attributes).
  const float bound = static_cast<float>(policy.bound);
  AddInitializer(graph, "bound", {}, {bound});
  AddNode(graph, "Mul", {"y", "bound"}, "bound_times_y");
  onnx::NodeProto* clip = AddNode(graph, "Clip", {"bound_times_y"}, "action");
  for (const auto& [name, value] : {std::pair{"min", -bound}, std::pair{"max", bound}}) {
    onnx::AttributeProto* a = clip->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::FLOAT);
    a->set_f(value);
  }
  return model.SerializeAsString();
}

std::string CHeader(const PolicyExport& policy) {
  Check(policy);
  const std::vector<LayerView> layers = Layers(policy.network);
  const int obs_dim = policy.network.input_size(), outputs = policy.network.output_size();
  const int width = *std::max_element(policy.network.sizes().begin(), policy.network.sizes().end());
  const std::string bound = CFloat(static_cast<float>(policy.bound));

  std::string h;
  h += "/* attractor_policy: an attractor-selection policy (attractor-evaluator export).\n"
       " *\n";
  h += " * System:        " + CommentSafe(policy.system) + "\n";
  h += " * Policy file:   " + CommentSafe(policy.source) + " (MLP " +
       network_params::SizesText(policy.network.sizes()) + ", ReLU hidden layers, tanh output)\n";
  h += " * Bound:         F = " + ShortestNumber(policy.bound) + "\n";
  h += " * Observations:  " + ObservationNames(policy.domain) + " (" + std::to_string(obs_dim) +
       " floats, in this order)\n";
  h += " * Scaled from:   " + DomainText(policy.domain) + " to [-1, 1]\n";
  h += " *\n"
       " *   void attractor_policy(const float obs[], float* action);\n"
       " *\n"
       " * writes ATTRACTOR_POLICY_ACTION_DIM actions for one observation:\n"
       " *   s = scale * obs + offset        (2 (obs - lo) / (hi - lo) - 1 per coordinate)\n"
       " *   h = relu(W h + b) per hidden layer, y = tanhf(W h + b)\n"
       " *   action = clip(ATTRACTOR_POLICY_BOUND * y, -ATTRACTOR_POLICY_BOUND, "
       "ATTRACTOR_POLICY_BOUND)\n"
       " * C99, <math.h> only (link with -lm). The header defines the function and its\n"
       " * constants: include it in one .c file. Thread-safe (no state).\n */\n";
  h += "#ifndef ATTRACTOR_POLICY_H\n#define ATTRACTOR_POLICY_H\n\n#include <math.h>\n\n";
  h += "#define ATTRACTOR_POLICY_OBS_DIM " + std::to_string(obs_dim) + "\n";
  h += "#define ATTRACTOR_POLICY_ACTION_DIM " + std::to_string(outputs) + "\n";
  h += "#define ATTRACTOR_POLICY_BOUND " + bound + "\n\n";
  h += "static const float attractor_policy_scale[" + std::to_string(obs_dim) +
       "] = " + CFloats(Scale(policy.domain)) + ";\n";
  h += "static const float attractor_policy_offset[" + std::to_string(obs_dim) +
       "] = " + CFloats(Offset(policy.domain)) + ";\n";
  for (size_t l = 0; l < layers.size(); ++l) {
    const LayerView& L = layers[l];
    const std::string id = std::to_string(l);
    h += "\n/* Layer " + id + ": " + std::to_string(L.in) + " -> " + std::to_string(L.out) +
         ", W row-major (out x in). */\n";
    h += "static const float attractor_policy_w" + id + "[" + std::to_string(L.out) + " * " +
         std::to_string(L.in) + "] = " + CFloats(L.RowMajorW()) + ";\n";
    h += "static const float attractor_policy_b" + id + "[" + std::to_string(L.out) +
         "] = " + CFloats(std::vector<float>(L.b, L.b + L.out)) + ";\n";
  }

  h += "\nvoid attractor_policy(const float obs[], float* action);\n\n";
  h += "void attractor_policy(const float obs[], float* action) {\n";
  h += "  float a[" + std::to_string(width) + "], b[" + std::to_string(width) + "];\n";
  h += "  int i, j;\n";
  h += "  for (j = 0; j < " + std::to_string(obs_dim) +
       "; ++j) a[j] = attractor_policy_scale[j] * obs[j] + attractor_policy_offset[j];\n";
  // Layers alternate between a and b.
  for (size_t l = 0; l < layers.size(); ++l) {
    const LayerView& L = layers[l];
    const std::string id = std::to_string(l), in = l % 2 ? "b" : "a", out = l % 2 ? "a" : "b";
    const bool last = l + 1 == layers.size();
    h += "  for (i = 0; i < " + std::to_string(L.out) + "; ++i) {\n";
    h += "    float s = attractor_policy_b" + id + "[i];\n";
    h += "    for (j = 0; j < " + std::to_string(L.in) + "; ++j) s += attractor_policy_w" + id +
         "[i * " + std::to_string(L.in) + " + j] * " + in + "[j];\n";
    h += last ? "    " + out + "[i] = tanhf(s);\n" : "    " + out + "[i] = s > 0.0f ? s : 0.0f;\n";
    h += "  }\n";
  }
  const std::string y = layers.size() % 2 ? "b" : "a";
  h += "  for (i = 0; i < " + std::to_string(outputs) + "; ++i) {\n";
  h += "    const float u = ATTRACTOR_POLICY_BOUND * " + y + "[i];\n";
  h += "    action[i] = u < -ATTRACTOR_POLICY_BOUND ? -ATTRACTOR_POLICY_BOUND\n"
       "              : u > ATTRACTOR_POLICY_BOUND  ? ATTRACTOR_POLICY_BOUND\n"
       "                                            : u;\n";
  h += "  }\n}\n\n#endif /* ATTRACTOR_POLICY_H */\n";
  return h;
}

}  // namespace attractor
