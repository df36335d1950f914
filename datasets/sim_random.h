// Portable deterministic random numbers for the simulator: the same seed gives the same
// sequence on every platform (std:: distributions are implementation-defined, so they are not
// used; std::mt19937_64's raw output is fixed by the standard).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace vins::datasets {

/// SplitMix64 finalizer: a well-mixed 64-bit hash of x.
inline std::uint64_t sim_mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// Seed of an independent stream `stream` derived from the user seed.
inline std::uint64_t sim_stream_seed(std::uint64_t seed, std::uint64_t stream) {
  return sim_mix64(sim_mix64(seed) ^ sim_mix64(stream + 0x632BE59BD9B4E019ULL));
}

/// Uniform and Gaussian draws from std::mt19937_64 with our own (portable) transforms.
class SimRandom {
 public:
  /// Generator of stream `stream` of seed `seed`.
  SimRandom(std::uint64_t seed, std::uint64_t stream) : engine_(sim_stream_seed(seed, stream)) {}

  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  int index(int n) { return static_cast<int>(uniform() * n); }
  /// Standard normal (Box-Muller, both values used).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 6.283185307179586 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

/// Stream identifiers (one independent random stream each).
enum SimStream : std::uint64_t {
  kStreamImu = 1,
  kStreamScene = 2,
  kStreamTexture = 3,
  kStreamTrajectory = 4,
  kStreamPixelNoise = 5,
  kStreamImuLead = 6,
  kStreamTrackNoise = 7,
  kStreamOccluder = 8,
};

}  // namespace vins::datasets
