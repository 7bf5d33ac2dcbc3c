#include "worker_pool.hpp"

#include <spdlog/spdlog.h>

namespace pathkd::server {

WorkerPool::WorkerPool(std::string name, uint32_t threads) : name_(std::move(name)) {
  if (threads == 0) threads = 1;
  threads_.reserve(threads);
  for (uint32_t i = 0; i < threads; ++i) threads_.emplace_back([this] { run(); });
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::post(Task task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    tasks_.push_back(std::move(task));
  }
  wake_.notify_one();
}

void WorkerPool::stop() {
  std::deque<Task> dropped;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    dropped.swap(tasks_);
  }
  wake_.notify_all();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
  // Destroyed outside the lock: a task's captures may own handlers whose
  // destructors post more work.
  dropped.clear();
}

size_t WorkerPool::queued() const {
  std::lock_guard lock(mutex_);
  return tasks_.size();
}

void WorkerPool::run() {
  for (;;) {
    Task task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !tasks_.empty(); });
      if (stopping_) return;
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    try {
      task();
    } catch (const std::exception& e) {
      // A task reports its own errors; reaching here is a bug, but it must
      // not take the server down.
      spdlog::error("{} worker: task threw: {}", name_, e.what());
    }
  }
}

void SerialQueue::post(std::shared_ptr<void> owner, WorkerPool::Task task) {
  bool start = false;
  {
    std::lock_guard lock(mutex_);
    tasks_.push_back(std::move(task));
    if (!running_) running_ = start = true;
  }
  if (start) pool_.post([this, owner = std::move(owner)] { drain_one(owner); });
}

void SerialQueue::drain_one(std::shared_ptr<void> owner) {
  WorkerPool::Task task;
  {
    std::lock_guard lock(mutex_);
    task = std::move(tasks_.front());
    tasks_.pop_front();
  }
  task();
  bool more = false;
  {
    std::lock_guard lock(mutex_);
    more = !tasks_.empty();
    if (!more) running_ = false;
  }
  // One task per pool slot, then requeue: other scenes' builds interleave.
  if (more) pool_.post([this, owner = std::move(owner)] { drain_one(owner); });
}

}  // namespace pathkd::server
