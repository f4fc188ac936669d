#include <omp.h>

#include <thread>

#include "sprayplan/dist/coordinator.h"
#include "sprayplan/dist/in_process_transport.h"
#include "sprayplan/dist/worker.h"
#include "sprayplan/error.h"

namespace sprayplan::dist {

DistributedResult run_in_process(Mesh mesh, const PlanOptions& options, CoordinatorOptions co,
                                 const ProgressFn& progress) {
  const int workers = std::max(1, options.distribution.workers);
  auto hub = InProcessHub::create();
  auto coordinator_side = hub->coordinator();
  const int cores = omp_get_max_threads();
  const int per_worker = std::max(1, cores / workers);
  std::vector<std::unique_ptr<WorkerTransport>> endpoints;
  std::vector<std::unique_ptr<Worker>> crew;
  std::vector<std::thread> threads;
  for (int k = 0; k < workers; ++k) {
    const std::string id = "in-process-" + std::to_string(k);
    endpoints.push_back(hub->worker(id));
    WorkerOptions wo;
    wo.worker_id = id;
    wo.threads = per_worker;
    crew.push_back(std::make_unique<Worker>(*endpoints.back(), wo));
  }
  threads.reserve(crew.size());
  for (auto& w : crew) threads.emplace_back([&w] { w->run(); });
  auto stop_all = [&] {
    for (auto& w : crew) w->stop();
    for (auto& th : threads)
      if (th.joinable()) th.join();
  };
  co.min_workers = workers;
  co.transport_name = "in-process";
  co.worker_wait_s = 30;
  try {
    DistributedResult r = Coordinator(*coordinator_side, co).run(std::move(mesh), options, progress);
    stop_all();
    return r;
  } catch (...) {
    stop_all();
    throw;
  }
}

}  // namespace sprayplan::dist
