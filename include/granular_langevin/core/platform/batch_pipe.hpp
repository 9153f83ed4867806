// Hands full batches of samples from the engine's thread to one consumer thread (building and
// publishing messages, or writing a bag), so that the engine never waits for serialisation or
// I/O: on two cores the engine keeps one to itself. Bounded: when the consumer is `capacity`
// batches behind, push() waits, so nothing is ever dropped. Hand-written (a mutex and two
// condition variables): the traffic is a few hundred batches per second, and no Debian library
// offers a bounded queue that hands the emptied buffers back for reuse.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "granular_langevin/core/measure/sample_stream.hpp"

namespace granular_langevin::core {

class BatchPipe {
 public:
  // consumer(samples, first): first is the stream index of samples[0]. Runs on the pipe's own
  // thread, one batch at a time, in push order.
  using Consumer = std::function<void(const std::vector<Sample>&, std::uint64_t)>;
  explicit BatchPipe(Consumer consumer, std::size_t capacity = 4);
  ~BatchPipe();  // finishes; an exception of the consumer not yet reported is dropped here
  BatchPipe(const BatchPipe&) = delete;
  BatchPipe& operator=(const BatchPipe&) = delete;

  // Moves the batch to the consumer and leaves `batch` empty (a recycled buffer, with capacity).
  // A consumer's exception is rethrown here (or by drain / finish); the pipe then takes no more.
  void push(std::vector<Sample>& batch, std::uint64_t first);
  void drain();   // returns once the consumer has handled every pushed batch
  void finish();  // drain, then stop the thread (idempotent)

 private:
  struct Item {
    std::vector<Sample> samples;
    std::uint64_t first = 0;
  };
  void work();

  Consumer consumer_;
  std::size_t capacity_;
  std::mutex mutex_;
  std::condition_variable has_work_, has_room_;
  std::deque<Item> queue_;
  std::vector<std::vector<Sample>> spare_;  // emptied buffers, back to the producer
  bool busy_ = false, stopping_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace granular_langevin::core
