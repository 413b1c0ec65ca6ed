// The DDPG replay buffer: a ring of the newest `capacity` transitions (paper:
// 10^6), states stored scaled (ObservationScaler) in float, sampled uniformly
// with replacement into a TransitionBatch.
// Memory: (2 * state_dim + 3) floats per transition (36 MB at 10^6, 3-d states).
// Not thread-safe; the learner owns it.
#pragma once

#include <cstdint>
#include <vector>

#include "common/rng.h"
#include "learner/ddpg_update.h"

namespace attractor::learner {

class ReplayBuffer {
 public:
  ReplayBuffer(int state_dim, int64_t capacity);
  // s, s2: state_dim scaled values each; a: normalized action.
  void Add(const Scalar* s, Scalar a, Scalar r, const Scalar* s2, bool terminal);
  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int64_t added() const { return added_; }  // ever, including overwritten
  void Clear() { size_ = 0, next_ = 0; }
  // n transitions, uniform with replacement; requires size() > 0.
  void Sample(int n, Rng* rng, TransitionBatch* batch) const;
  // Raw rows (for checkpoints): row i = [s, a, r, s2, terminal], oldest first.
  std::vector<Scalar> Rows() const;
  void Restore(const std::vector<Scalar>& rows, int64_t added);
  int row_size() const { return 2 * dim_ + 3; }

 private:
  int dim_;
  int64_t capacity_, size_ = 0, next_ = 0, added_ = 0;
  std::vector<Scalar> data_;  // capacity_ rows of row_size()
};

}  // namespace attractor::learner
