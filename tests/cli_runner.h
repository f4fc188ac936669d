#pragma once
// Runs the `sprayplan` binary the way a user does and captures what it says.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace sprayplan::test {

struct CliRun {
  int status = -1;  // exit status; 128 + signal when it died of one
  std::string out, err;
  int err_lines() const {
    int n = 0;
    for (char c : err) n += c == '\n';
    return n;
  }
};

inline std::string scratch_dir(const std::string& name) {
  const std::string dir = std::string(SPRAYPLAN_TEST_TMP_DIR) + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `binary args` through /bin/sh; `shell` runs first in the same /bin/sh (a ulimit, a trap,
/// a command such as setpriv that the binary is then an argument of).
inline CliRun run_program(const std::string& binary, const std::string& args, const std::string& dir,
                          const std::string& shell = "") {
  const std::string out = dir + "/stdout.txt", err = dir + "/stderr.txt";
  const std::string cmd = shell + " " + binary + " " + args + " >" + out + " 2>" + err;
  const int raw = std::system(cmd.c_str());
  CliRun r;
  if (WIFEXITED(raw))
    r.status = WEXITSTATUS(raw);
  else if (WIFSIGNALED(raw))
    r.status = 128 + WTERMSIG(raw);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

inline CliRun run_cli(const std::string& args, const std::string& dir, const std::string& shell = "") {
  return run_program(SPRAYPLAN_BINARY, args, dir, shell);
}

}  // namespace sprayplan::test
