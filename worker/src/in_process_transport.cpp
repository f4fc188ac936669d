#include "sprayplan/dist/in_process_transport.h"

#include <cstdio>

namespace sprayplan::dist {

namespace {

template <class M>
bool accept(const M& m, std::int64_t& rejected) {
  std::string why;
  if (validate(m, &why)) return true;
  ++rejected;
  std::fprintf(stderr, "sprayplan: dropped an invalid message: %s\n", why.c_str());
  return false;
}

}  // namespace

class InProcessCoordinator final : public CoordinatorTransport {
 public:
  explicit InProcessCoordinator(std::shared_ptr<InProcessHub> hub) : hub_(std::move(hub)) {}

  void publish_job(const JobDescription& job) override {
    auto copy = std::make_shared<const JobDescription>(job);
    std::lock_guard lock(hub_->mutex_);
    hub_->jobs_[job.job_id] = std::move(copy);
    hub_->ended_.erase(job.job_id);
    hub_->changed_.notify_all();
  }
  void publish_task(const PatchTask& task) override {
    auto copy = std::make_shared<const PatchTask>(task);
    std::lock_guard lock(hub_->mutex_);
    hub_->tasks_[{task.job_id, task.patch_id}] = std::move(copy);
    hub_->changed_.notify_all();
  }
  void publish_assignment(const Assignment& a) override {
    std::lock_guard lock(hub_->mutex_);
    hub_->assignments_[a.worker_id].push_back(a);
    hub_->changed_.notify_all();
  }
  void publish_status(const JobStatus& s) override {
    std::lock_guard lock(hub_->mutex_);
    hub_->last_status_ = s;
  }
  std::vector<WorkerInfo> workers() override {
    std::lock_guard lock(hub_->mutex_);
    std::vector<WorkerInfo> out;
    for (const auto& [id, info] : hub_->workers_) out.push_back(info);
    return out;
  }
  std::optional<PatchResult> wait_result(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(hub_->mutex_);
    const std::uint64_t generation = hub_->worker_generation_;
    hub_->changed_.wait_for(lock, timeout,
                            [&] { return !hub_->results_.empty() || hub_->worker_generation_ != generation; });
    while (!hub_->results_.empty()) {
      PatchResult r = std::move(hub_->results_.front());
      hub_->results_.pop_front();
      if (accept(r, rejected_)) return r;
    }
    return std::nullopt;
  }
  void end_job(const std::string& job_id) override {
    std::lock_guard lock(hub_->mutex_);
    hub_->ended_.insert(job_id);
    hub_->jobs_.erase(job_id);
    for (auto it = hub_->tasks_.begin(); it != hub_->tasks_.end();)
      it = it->first.first == job_id ? hub_->tasks_.erase(it) : std::next(it);
    hub_->changed_.notify_all();
  }
  std::int64_t rejected() const override { return rejected_; }

 private:
  std::shared_ptr<InProcessHub> hub_;
  std::int64_t rejected_ = 0;
};

class InProcessWorker final : public WorkerTransport {
 public:
  InProcessWorker(std::shared_ptr<InProcessHub> hub, std::string id) : hub_(std::move(hub)), id_(std::move(id)) {}
  ~InProcessWorker() override {
    std::lock_guard lock(hub_->mutex_);
    auto it = hub_->workers_.find(id_);
    if (it != hub_->workers_.end() && it->second.alive) {
      it->second.alive = false;
      ++hub_->worker_generation_;
      hub_->changed_.notify_all();
    }
  }
  InProcessWorker(const InProcessWorker&) = delete;
  InProcessWorker& operator=(const InProcessWorker&) = delete;

  void publish_status(const WorkerStatus& s) override {
    if (!accept(s, rejected_)) return;
    std::lock_guard lock(hub_->mutex_);
    if (hub_->killed_.count(id_)) return;
    WorkerInfo& info = hub_->workers_[id_];
    const bool news = !info.alive || info.status.state != s.state || info.status.worker_id.empty();
    info.status = s;
    info.alive = true;
    if (news) {
      ++hub_->worker_generation_;
      hub_->changed_.notify_all();
    }
  }
  std::optional<Assignment> wait_assignment(std::chrono::milliseconds timeout) override {
    std::unique_lock lock(hub_->mutex_);
    auto& queue = hub_->assignments_[id_];
    hub_->changed_.wait_for(lock, timeout, [&] { return !queue.empty() || hub_->killed_.count(id_) > 0; });
    if (hub_->killed_.count(id_)) return std::nullopt;
    while (!queue.empty()) {
      Assignment a = queue.front();
      queue.pop_front();
      if (accept(a, rejected_)) return a;
    }
    return std::nullopt;
  }
  std::shared_ptr<const JobDescription> job(const std::string& job_id) override {
    std::lock_guard lock(hub_->mutex_);
    auto it = hub_->jobs_.find(job_id);
    if (it == hub_->jobs_.end()) return nullptr;
    if (!checked_jobs_.count(job_id) && !accept(*it->second, rejected_)) return nullptr;
    checked_jobs_.insert(job_id);
    return it->second;
  }
  std::shared_ptr<const PatchTask> task(const std::string& job_id, std::int32_t patch_id) override {
    std::lock_guard lock(hub_->mutex_);
    auto it = hub_->tasks_.find({job_id, patch_id});
    if (it == hub_->tasks_.end()) return nullptr;
    if (!accept(*it->second, rejected_)) return nullptr;
    return it->second;
  }
  std::size_t held_tasks() const override { return 0; }  // the hub's one copy, shared
  void publish_result(const PatchResult& r) override {
    std::lock_guard lock(hub_->mutex_);
    if (hub_->killed_.count(id_)) return;  // a killed worker's last words never arrive
    hub_->results_.push_back(r);
    hub_->changed_.notify_all();
  }
  bool job_ended(const std::string& job_id) override {
    std::lock_guard lock(hub_->mutex_);
    return hub_->ended_.count(job_id) > 0;
  }
  std::int64_t rejected() const override { return rejected_; }

 private:
  std::shared_ptr<InProcessHub> hub_;
  std::string id_;
  std::int64_t rejected_ = 0;
  std::set<std::string> checked_jobs_;
};

std::unique_ptr<CoordinatorTransport> InProcessHub::coordinator() {
  return std::make_unique<InProcessCoordinator>(shared_from_this());
}

std::unique_ptr<WorkerTransport> InProcessHub::worker(const std::string& worker_id) {
  return std::make_unique<InProcessWorker>(shared_from_this(), worker_id);
}

void InProcessHub::kill(const std::string& worker_id) {
  std::lock_guard lock(mutex_);
  killed_.insert(worker_id);
  auto it = workers_.find(worker_id);
  if (it != workers_.end()) it->second.alive = false;
  ++worker_generation_;
  changed_.notify_all();
}

}  // namespace sprayplan::dist
