// The simulator's own pseudo-random numbers: xoshiro256** seeded through splitmix64, normals by
// Box-Muller. Written out here because std::normal_distribution (and the other distributions)
// differ between standard libraries, and "same seed, same bytes" must hold on every machine.
#pragma once

#include <cmath>
#include <cstdint>

namespace plumb::sim {

// splitmix64 (Steele, Lea, Flood 2014): expands one 64-bit seed into well-mixed words.
inline std::uint64_t splitmix64(std::uint64_t* state) {
    std::uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
}

// Independent streams per purpose (scene layout, IMU noise, range noise, ...), so turning one
// noise source off does not change the draws of another.
enum class RngStream : std::uint64_t {
    kScene = 1,
    kMotion = 2,
    kImuNoise = 3,
    kRangeNoise = 4,
    kPattern = 5,
};

class Rng {
  public:
    explicit Rng(std::uint64_t seed, RngStream stream = RngStream::kScene) {
        std::uint64_t sm = seed ^ (static_cast<std::uint64_t>(stream) * 0xD1B54A32D192ED03ULL);
        for (auto& w : s_) w = splitmix64(&sm);
    }

    // xoshiro256** 1.0 (Blackman, Vigna 2018).
    std::uint64_t next_u64() {
        const std::uint64_t result = rotl(s_[1] * 5U, 7) * 9U;
        const std::uint64_t t = s_[1] << 17U;
        s_[2] ^= s_[0];
        s_[3] ^= s_[1];
        s_[1] ^= s_[2];
        s_[0] ^= s_[3];
        s_[2] ^= t;
        s_[3] = rotl(s_[3], 45);
        return result;
    }

    // Uniform in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next_u64() >> 11U) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    // Uniform integer in [lo, hi] (hi - lo small; the modulo bias is below 2^-40).
    int uniform_int(int lo, int hi) {
        const auto span = static_cast<std::uint64_t>(hi - lo + 1);
        return lo + static_cast<int>(next_u64() % span);
    }

    // Standard normal by the Box-Muller transform; the second value of each pair is kept.
    double normal() {
        if (has_spare_) {
            has_spare_ = false;
            return spare_;
        }
        double u1 = uniform();
        while (u1 <= 0.0) u1 = uniform();
        const double u2 = uniform();
        const double r = std::sqrt(-2.0 * std::log(u1));
        const double a = 2.0 * 3.14159265358979323846 * u2;
        spare_ = r * std::sin(a);
        has_spare_ = true;
        return r * std::cos(a);
    }

  private:
    static std::uint64_t rotl(std::uint64_t x, int k) {
        return (x << static_cast<unsigned>(k)) | (x >> static_cast<unsigned>(64 - k));
    }

    std::uint64_t s_[4] = {};
    double spare_ = 0.0;
    bool has_spare_ = false;
};

}  // namespace plumb::sim
