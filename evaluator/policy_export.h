// A policy's deployed map as a file other programs run: an ONNX model or a
// C99 header. Both compute, per observation s (ObsDim() floats, the system's
// observation order):
//   s' = 2 (s - lo) / (hi - lo) - 1        per coordinate, by the domain
//   h  = relu(W h + b) per hidden layer, y = tanh(W h + b)
//   action = clip(bound * y, -bound, bound)
// which is MlpPolicy::Act (common/policy/mlp_policy.h) followed by the
// environment's bound and clip (common/episode.h), in float32.
// Stateless functions; safe from any thread.
#pragma once

#include <string>
#include <vector>

#include "common/dynamical_system.h"
#include "common/policy/mlp.h"

namespace attractor {

// What is exported. Requires network's output activation tanh (a policy),
// domain of network.input_size() intervals with lo < hi, bound finite > 0.
struct PolicyExport {
  Mlp network;
  Domain domain;       // observation scaling; its names are the observations'
  double bound = 0.0;  // F
  std::string system;  // the system's name (documentation only)
  std::string source;  // the policy file (documentation only)
};

// The ONNX model (opset 10, IR version 5), serialized: input "obs" float32
// [N, obs_dim] (N symbolic), output "action" float32 [N, outputs]; nodes Mul
// and Add (scaling), Gemm (transB = 1, W out x in) per layer, Relu, Tanh,
// Mul by bound, Clip to [-bound, bound] (min and max attributes: opset 10
// is the last with that Clip, which OpenCV 4.6's importer needs). producer_name
// "attractor-evaluator"; metadata_props system, bound, observations,
// layer_sizes, source. Throws InputError unless the requirements above hold.
std::string OnnxModel(const PolicyExport& policy);

// A C99 header: the parameters as static const float arrays and
//   void attractor_policy(const float obs[], float* action);
// (obs: obs_dim values, action: outputs values), using only <math.h>
// (tanhf). It defines the function: include it in one .c file. Throws
// InputError unless the requirements above hold.
std::string CHeader(const PolicyExport& policy);

}  // namespace attractor
