#pragma once
// A seeded generator whose sequence is fixed by the C++ standard (mt19937_64) with our own
// conversion to [0, 1): std::uniform_real_distribution is implementation-defined, and results
// must be the same for a seed on every platform.

#include <cstdint>
#include <random>

namespace sprayplan {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  std::uint64_t bits() { return engine_(); }

 private:
  std::mt19937_64 engine_;
};

/// Derives independent stream seeds from one user seed (samples, each gun level, dense set).
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace sprayplan
