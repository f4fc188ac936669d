#include "sprayplan/resident_memory.h"

#include <cstdio>
#include <cstring>

namespace sprayplan {

double peak_resident_mib() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  double kib = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::strncmp(line, "VmHWM:", 6) == 0) {
      std::sscanf(line + 6, "%lf", &kib);
      break;
    }
  std::fclose(f);
  return kib / 1024;
}

}  // namespace sprayplan
