// Discovery with and without DDS-Security (issue 10): the time from creating a coordinator's
// participant and N workers' participants (one process, as many participants as processes
// would have) until the coordinator holds every worker's status. With security that includes
// loading and checking each folder, the PKI-DH handshake of every pair of participants that
// discover each other (the workers see each other too: (N+1)·N/2 of them) and the key exchange.
//
//   bench_dds_handshake PKI [REPEATS]    PKI: a make-pki.sh folder with worker-1 .. worker-8
//                                        (bench/bench_security.sh makes one and runs this)
// Domains 168-179 (one per measurement; at most 3 repeats), the built-in localhost-only profile.
// A third argument N measures N workers only.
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
      std::fprintf(stderr, "bench_dds_handshake: %d of %d workers after 20 s\n",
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
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_dds_handshake PKI [REPEATS]\n");
    return 2;
  }
  const std::string pki = argv[1];
  const int repeats = argc > 2 ? std::clamp(std::atoi(argv[2]), 1, 3) : 3;
  std::printf("| workers | plain: all discovered (s) | secure (s) | secure - plain (s) |\n|---|---|---|---|\n");
  int domain = 168;
  std::vector<int> sizes{2, 8};
  if (argc > 3) sizes = {std::atoi(argv[3])};
  for (int n : sizes) {
    std::vector<double> plain, secure;
    for (int r = 0; r < repeats; ++r) {
      // A fresh domain each time: participants of an earlier measurement in this process linger
      // in the others' discovery for a while and slowed a later one on the same domain.
      plain.push_back(discover(n, "", domain++));
      secure.push_back(discover(n, pki, domain++));
    }
    std::sort(plain.begin(), plain.end());
    std::sort(secure.begin(), secure.end());
    const double p = plain[plain.size() / 2], s = secure[secure.size() / 2];
    std::printf("| %d | %.3f | %.3f | %.3f |\n", n, p, s, s - p);
  }
  std::printf("(median of %d; one process, one participant per worker and one for the coordinator)\n", repeats);
  return 0;
}
