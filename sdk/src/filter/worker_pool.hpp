// A fixed set of worker threads that run one indexed task list at a time, with the calling
// thread taking part. No allocation per run: tasks are a function pointer and a context.
// Which thread runs which index does not matter to the results: every index writes only its own
// outputs (the filter gives each user's update its own index). A task is told which worker runs
// it (0: the calling thread, 1..workers: the pool's), so that it can use that worker's scratch.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <thread>
#include <vector>

namespace comocap::filter {

class WorkerPool {
 public:
  using Task = void (*)(void* context, size_t index, size_t worker);

  explicit WorkerPool(unsigned workers) {
    threads_.reserve(workers);
    for (unsigned i = 0; i < workers; ++i) threads_.emplace_back([this, i] { loop(i + 1); });
  }
  ~WorkerPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) t.join();
  }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Runs task(context, i) for i in [0, count) and returns when all are done.
  void run(size_t count, Task task, void* context) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = task;
      context_ = context;
      count_ = count;
      next_.store(0);
      remaining_ = threads_.size();
      ++generation_;
    }
    wake_.notify_all();
    drain(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return remaining_ == 0; });
  }

 private:
  void drain(size_t worker) {
    for (size_t i = next_.fetch_add(1); i < count_; i = next_.fetch_add(1)) task_(context_, i, worker);
  }
  void loop(size_t worker) {
    size_t seen = 0;
    while (true) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      drain(worker);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        --remaining_;
      }
      done_.notify_one();
    }
  }

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  Task task_ = nullptr;
  void* context_ = nullptr;
  size_t count_ = 0;
  std::atomic<size_t> next_{0};
  size_t remaining_ = 0;
  size_t generation_ = 0;
  bool stop_ = false;
};

}  // namespace comocap::filter
