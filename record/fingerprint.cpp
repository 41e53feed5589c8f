#include "record/fingerprint.hpp"

#include "sim/build_info_gen.hpp"
#include "sim/source_digest_gen.hpp"

namespace record {

std::string cpu_features() {
  std::string out;
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  auto add = [&out](bool has, const char* name) {
    if (!has) return;
    if (!out.empty()) out += ' ';
    out += name;
  };
  // __builtin_cpu_supports needs string literals, hence one line per feature.
  add(__builtin_cpu_supports("sse2"), "sse2");
  add(__builtin_cpu_supports("sse3"), "sse3");
  add(__builtin_cpu_supports("ssse3"), "ssse3");
  add(__builtin_cpu_supports("sse4.1"), "sse4.1");
  add(__builtin_cpu_supports("sse4.2"), "sse4.2");
  add(__builtin_cpu_supports("popcnt"), "popcnt");
  add(__builtin_cpu_supports("avx"), "avx");
  add(__builtin_cpu_supports("avx2"), "avx2");
  add(__builtin_cpu_supports("fma"), "fma");
  add(__builtin_cpu_supports("bmi"), "bmi");
  add(__builtin_cpu_supports("bmi2"), "bmi2");
  add(__builtin_cpu_supports("avx512f"), "avx512f");
  if (out.empty()) out = "x86 (none of the listed features)";
#elif defined(__aarch64__)
  out = "aarch64";
#else
  out = "unknown";
#endif
  return out;
}

BuildFingerprint current_build() {
  BuildFingerprint f;
  f.version = STAPLESIM_VERSION;
  f.compiler = STAPLESIM_BUILD_COMPILER;
  f.flags = STAPLESIM_BUILD_FLAGS;
  f.build_type = STAPLESIM_BUILD_TYPE;
  f.system = STAPLESIM_BUILD_SYSTEM;
  f.cpu_features = cpu_features();
  f.source_digest = STAPLESIM_SOURCE_DIGEST;
  return f;
}

}  // namespace record
