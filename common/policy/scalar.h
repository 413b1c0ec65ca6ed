// Numeric types of the learner's networks.
//
// Layout: one column per sample. A batch of n inputs of dimension d is a d x n
// column-major Eigen matrix, so every dense layer is one GEMM W (out x in) * X
// (in x n) with contiguous per-sample columns.
//
// Scalar: float, chosen by measurement (build/bin/attractor-bench, AMD EPYC
// 2.1 GHz, one core, RelWithDebInfo, Eigen single-threaded; other jobs running):
//                                 float          double
//   -march=x86-64-v3 (default)
//     BM_DdpgUpdate (paper, mb 64)  2,330-2,610/s  1,480-1,540/s
//     BM_CemFit (1,920 pairs, 10 ep) 11.3-12.2 ms   17.3-19.0 ms
//     BM_ActorInference/1024        2.33-2.39 M/s  1.29-1.32 M/s
//   ATTRACTOR_ARCH="" (x86-64 SSE2)
//     BM_DdpgUpdate                 1,270/s        730/s
//     BM_CemFit                     21.0 ms        35.7 ms
//     BM_ActorInference/1024        1.05 M/s       0.51 M/s
// Float is 1.6-1.8x faster and its 24-bit mantissa is ample for policies with
// O(10) inputs and outputs in [-1, 1]. The network classes are templates
// instantiated for float and double; double serves the gradient-check tests
// and the float/double benchmarks.
#pragma once

#include <Eigen/Core>
#include <string>

namespace attractor {

// The one place the production precision is chosen.
using Scalar = float;

template <typename T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;  // column-major
template <typename T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;

// Activation of a layer's output.
enum class Activation { kIdentity, kTanh, kRelu };

// "identity", "tanh", "relu".
std::string ActivationName(Activation a);
// Inverse of ActivationName; throws attractor::InputError on an unknown name.
Activation ParseActivation(const std::string& name);

}  // namespace attractor
