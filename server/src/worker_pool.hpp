// Threads that run engine work (builds, traces) away from the socket threads,
// and a serial queue on top of them for work that must not overlap.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pathkd::server {

/// A fixed set of threads draining one FIFO queue.
class WorkerPool {
 public:
  using Task = std::function<void()>;
  WorkerPool(std::string name, uint32_t threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Queues a task; after stop() tasks are dropped. Tasks must not throw.
  void post(Task task);
  /// Drops queued tasks, waits for running ones, joins the threads.
  void stop();
  /// Tasks queued and not yet started.
  size_t queued() const;

 private:
  void run();

  std::string name_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Task> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

/// Runs its tasks on a pool one at a time, in posting order (a Scene may be
/// used by one thread at a time, and its frames must build in order).
/// The queue lives inside its owner; `owner` keeps it alive while a task is
/// queued on the pool, and queued tasks need not own it (no reference cycle
/// when the pool drops them at shutdown).
class SerialQueue {
 public:
  explicit SerialQueue(WorkerPool& pool) : pool_(pool) {}
  void post(std::shared_ptr<void> owner, WorkerPool::Task task);

 private:
  void drain_one(std::shared_ptr<void> owner);

  WorkerPool& pool_;
  std::mutex mutex_;
  std::deque<WorkerPool::Task> tasks_;
  bool running_ = false;
};

}  // namespace pathkd::server
