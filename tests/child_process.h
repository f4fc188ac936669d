#pragma once
// The sprayplan binary as a child process (multi-process tests): started with its output in a
// log file, waited for with a time limit, SIGKILLed when the test lets go of it.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace sprayplan::test {

struct Process {
  pid_t pid = -1;
  ~Process() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  /// Exit status, or -1 after `timeout_s` (the process is then left running).
  int wait(double timeout_s) {
    const auto t0 = std::chrono::steady_clock::now();
    int status = 0;
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
      const pid_t r = waitpid(pid, &status, WNOHANG);
      if (r == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
};

/// Starts `binary` with `args`, its output into `log`.
inline std::unique_ptr<Process> start_program(const std::string& binary, const std::vector<std::string>& args,
                                              const std::string& log) {
  std::vector<std::string> a{binary};
  a.insert(a.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  auto p = std::make_unique<Process>();
  const int rc = posix_spawn(&p->pid, a[0].c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) p->pid = -1;
  return p;
}

/// Starts the sprayplan binary with `args`, its output into `log`.
inline std::unique_ptr<Process> start(const std::vector<std::string>& args, const std::string& log) {
  return start_program(SPRAYPLAN_BINARY, args, log);
}

}  // namespace sprayplan::test
