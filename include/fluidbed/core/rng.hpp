#pragma once
// Random numbers that are the same on every machine and rank count: xoshiro256** seeded by splitmix64, with
// our own uniform/normal transforms (std:: distributions differ between library versions), and a counter-based
// normal(seed, id, counter) so that per-particle draws do not depend on which rank holds the particle.
#include <cmath>
#include <cstdint>

namespace fb {

inline uint64_t splitmix64(uint64_t &s) {
  uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

class Rng {
public:
  explicit Rng(uint64_t seed = 1) { reseed(seed); }
  void reseed(uint64_t seed) {
    uint64_t s = seed;
    for (auto &x : s_) x = splitmix64(s);
  }
  uint64_t next() {
    const uint64_t r = rotl(s_[1] * 5, 7) * 9, t = s_[1] << 17;
    s_[2] ^= s_[0], s_[3] ^= s_[1], s_[1] ^= s_[2], s_[0] ^= s_[3], s_[2] ^= t, s_[3] = rotl(s_[3], 45);
    return r;
  }
  double uniform() { return (double)(next() >> 11) * 0x1.0p-53; } // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

// A standard normal value determined by (seed, id, counter) alone (Box-Muller on two hashed uniforms).
inline double hashed_normal(uint64_t seed, uint64_t id, uint64_t counter) {
  uint64_t s = seed ^ (id * 0xd1342543de82ef95ULL) ^ (counter * 0x9e3779b97f4a7c15ULL);
  double u1 = ((splitmix64(s) >> 11) + 1) * 0x1.0p-53; // (0, 1]
  double u2 = (splitmix64(s) >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

} // namespace fb
