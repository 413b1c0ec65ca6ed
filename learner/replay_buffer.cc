#include "learner/replay_buffer.h"

#include <algorithm>
#include <stdexcept>

namespace attractor::learner {

ReplayBuffer::ReplayBuffer(int state_dim, int64_t capacity)
    : dim_(state_dim), capacity_(capacity) {
  if (state_dim < 1 || capacity < 1)
    throw std::invalid_argument("ReplayBuffer: state_dim and capacity must be >= 1");
  data_.resize(static_cast<size_t>(capacity_) * row_size());
}

void ReplayBuffer::Add(const Scalar* s, Scalar a, Scalar r, const Scalar* s2, bool terminal) {
  Scalar* row = &data_[static_cast<size_t>(next_) * row_size()];
  std::copy_n(s, dim_, row);
  row[dim_] = a;
  row[dim_ + 1] = r;
  std::copy_n(s2, dim_, row + dim_ + 2);
  row[2 * dim_ + 2] = terminal ? Scalar(1) : Scalar(0);
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
  ++added_;
}

void ReplayBuffer::Sample(int n, Rng* rng, TransitionBatch* b) const {
  if (size_ == 0) throw std::logic_error("ReplayBuffer::Sample: empty buffer");
  b->s.resize(dim_, n);
  b->a.resize(1, n);
  b->r.resize(1, n);
  b->s2.resize(dim_, n);
  b->done.resize(1, n);
  for (int i = 0; i < n; ++i) {
    const int64_t k = static_cast<int64_t>(rng->NextU64() % static_cast<uint64_t>(size_));
    const Scalar* row = &data_[static_cast<size_t>(k) * row_size()];
    std::copy_n(row, dim_, b->s.col(i).data());
    b->a(0, i) = row[dim_];
    b->r(0, i) = row[dim_ + 1];
    std::copy_n(row + dim_ + 2, dim_, b->s2.col(i).data());
    b->done(0, i) = row[2 * dim_ + 2];
  }
}

std::vector<Scalar> ReplayBuffer::Rows() const {
  std::vector<Scalar> out;
  out.reserve(static_cast<size_t>(size_) * row_size());
  const int64_t first = size_ < capacity_ ? 0 : next_;
  for (int64_t j = 0; j < size_; ++j) {
    const Scalar* row = &data_[static_cast<size_t>((first + j) % capacity_) * row_size()];
    out.insert(out.end(), row, row + row_size());
  }
  return out;
}

void ReplayBuffer::Restore(const std::vector<Scalar>& rows, int64_t added) {
  if (rows.size() % row_size() != 0)
    throw std::invalid_argument("ReplayBuffer::Restore: rows are not whole transitions");
  const int64_t n = static_cast<int64_t>(rows.size()) / row_size();
  if (n > capacity_) throw std::invalid_argument("ReplayBuffer::Restore: more rows than capacity");
  std::copy(rows.begin(), rows.end(), data_.begin());
  size_ = n;
  next_ = n % capacity_;
  added_ = added;
}

}  // namespace attractor::learner
