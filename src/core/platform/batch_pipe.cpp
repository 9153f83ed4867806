#include "granular_langevin/core/platform/batch_pipe.hpp"

#include <utility>

namespace granular_langevin::core {

BatchPipe::BatchPipe(Consumer consumer, std::size_t capacity)
    : consumer_(std::move(consumer)), capacity_(capacity < 1 ? 1 : capacity), thread_([this] { work(); }) {}

BatchPipe::~BatchPipe() {
  try {
    finish();
  } catch (...) {  // already reported to the producer, or the producer is unwinding
  }
}

void BatchPipe::push(std::vector<Sample>& batch, std::uint64_t first) {
  std::unique_lock<std::mutex> lock(mutex_);
  has_room_.wait(lock, [&] { return queue_.size() < capacity_ || error_ || stopping_; });
  if (error_) std::rethrow_exception(error_);  // the pipe takes no more after a failure
  if (stopping_) return;
  queue_.push_back({std::move(batch), first});
  if (!spare_.empty()) {
    batch = std::move(spare_.back());
    spare_.pop_back();
  } else {
    batch = {};
  }
  batch.clear();
  has_work_.notify_one();
}

void BatchPipe::drain() {
  std::unique_lock<std::mutex> lock(mutex_);
  has_room_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
  if (error_) std::rethrow_exception(error_);  // the pipe takes no more after a failure
}

void BatchPipe::finish() {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (stopping_ && !thread_.joinable()) return;
    has_room_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
    stopping_ = true;
  }
  has_work_.notify_one();
  if (thread_.joinable()) thread_.join();
  std::unique_lock<std::mutex> lock(mutex_);
  std::exception_ptr e = std::exchange(error_, nullptr);
  if (e) std::rethrow_exception(e);
}

void BatchPipe::work() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      has_work_.wait(lock, [&] { return !queue_.empty() || stopping_; });
      if (queue_.empty()) return;  // stopping, and everything handled
      item = std::move(queue_.front());
      queue_.pop_front();
      busy_ = true;
    }
    try {
      consumer_(item.samples, item.first);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      queue_.clear();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    busy_ = false;
    item.samples.clear();
    if (spare_.size() < capacity_ + 1) spare_.push_back(std::move(item.samples));
    has_room_.notify_all();
  }
}

}  // namespace granular_langevin::core
