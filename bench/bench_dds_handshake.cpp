// Discovery with and without DDS-Security (issue 10): the time from creating a coordinator's
// participant and N workers' participants (one process, as many participants as processes
// would have) until the coordinator holds every worker's status. With security that includes
// loading and checking each folder, the PKI-DH handshake of every pair of participants that
// discover each other (the workers see each other too: (N+1)·N/2 of them) and the key exchange.
//
//   bench_dds_handshake PKI WORKERS plain|secure DOMAIN    prints the seconds
// PKI: a make-pki.sh folder with worker-1 .. worker-8; bench/bench_security.sh makes one and runs
// this once per measurement, each in a process of its own. In one process, after a few rounds of
// participants made and deleted, the 8 workers of a later round were found by nobody within 20 s
// (plain and secure alike); most likely their participant ids had passed the localhost
// profile's unicast discovery range (32), since each new participant of a process takes the
// next id. Not seen with a process per round.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "dds_transport.h"

namespace {

using namespace sprayplan::dist;
using Clock = std::chrono::steady_clock;

double discover(int workers, const std::string& pki, int domain) {
  const bool secure = !pki.empty();
  DdsOptions o;
  o.domain_id = domain;
  const auto t0 = Clock::now();
  if (secure) o.security_dir = pki + "/coordinator";
  auto coordinator = make_dds_coordinator_transport(o);
  std::vector<std::unique_ptr<WorkerTransport>> ws;
  for (int k = 1; k <= workers; ++k) {
    DdsOptions w = o;
    const std::string n = std::to_string(k);
    if (secure) w.security_dir = pki + "/worker-" + n;
    WorkerStatus s;
    s.worker_id = std::string("w").append(n);
    ws.push_back(make_dds_worker_transport(w, s.worker_id));
    s.host = "bench";
    ws.back()->publish_status(s);
  }
  while (true) {
    const auto seen = coordinator->workers();
    if (std::count_if(seen.begin(), seen.end(), [](const WorkerInfo& i) { return i.alive; }) >= workers) break;
    if (Clock::now() - t0 > std::chrono::seconds(20)) {
      std::fprintf(
          stderr, "bench_dds_handshake: %d of %d workers after 20 s\n",
          static_cast<int>(std::count_if(seen.begin(), seen.end(), [](const WorkerInfo& i) { return i.alive; })),
          workers);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5 || (std::string(argv[3]) != "plain" && std::string(argv[3]) != "secure")) {
    std::fprintf(stderr, "usage: bench_dds_handshake PKI WORKERS plain|secure DOMAIN\n");
    return 2;
  }
  const int workers = std::clamp(std::atoi(argv[2]), 1, 8);
  const double t =
      discover(workers, std::string(argv[3]) == "secure" ? std::string(argv[1]) : std::string(), std::atoi(argv[4]));
  std::printf("%.4f\n", t);
  return t < 0 ? 1 : 0;
}
