#include "record/fingerprint.hpp"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <thread>
#include <fstream>
#if defined(__aarch64__) && defined(__linux__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

#include "sim/build_info_gen.hpp"
#include "sim/mesh_io.hpp"
#include "sim/simd_path.hpp"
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
#elif defined(__aarch64__) && defined(__linux__)
  // The kernel's (or qemu-user's) hardware capabilities, named as in /proc/cpuinfo.
  const unsigned long hw = getauxval(AT_HWCAP);
  out = "aarch64";
  auto add = [&out, hw](unsigned long bit, const char* name) {
    if (hw & bit) (out += ' ') += name;
  };
  add(HWCAP_FP, "fp");
  add(HWCAP_ASIMD, "asimd");
  add(HWCAP_AES, "aes");
  add(HWCAP_CRC32, "crc32");
  add(HWCAP_ATOMICS, "atomics");
  add(HWCAP_FPHP, "fphp");
  add(HWCAP_ASIMDRDM, "asimdrdm");
  add(HWCAP_JSCVT, "jscvt");
  add(HWCAP_FCMA, "fcma");
  add(HWCAP_ASIMDDP, "asimddp");
  add(HWCAP_SVE, "sve");
#elif defined(__aarch64__)
  out = "aarch64";
#else
  out = "unknown";
#endif
  return out;
}

int usable_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return n;
  }
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::string emulation() {
  if (const char* e = std::getenv("STAPLESIM_EMULATED"); e && *e) return std::string("STAPLESIM_EMULATED=") + e;
  // qemu-user passes the host's /proc/cpuinfo through (qemu 7.2 for an aarch64 guest does): its
  // shape tells the host's architecture.
  bool x86_host = false, arm_host = false;
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);) {
    if (line.rfind("vendor_id", 0) == 0) x86_host = true;
    if (line.rfind("CPU implementer", 0) == 0) arm_host = true;
  }
#if defined(__x86_64__) || defined(__i386__)
  if (arm_host && !x86_host) return "an x86 build on an arm host (/proc/cpuinfo)";
#elif defined(__aarch64__) || defined(__arm__)
  if (x86_host && !arm_host) return "an arm build on an x86 host (/proc/cpuinfo)";
#endif
  // qemu-user's own settings (qemu-aarch64 -L ... sets none; binfmt setups often set QEMU_LD_PREFIX).
  for (const char* v : {"QEMU_LD_PREFIX", "QEMU_CPU", "QEMU_GUEST_BASE"})
    if (const char* e = std::getenv(v); e && *e) return std::string(v) + " is set";
  return "";
}

BuildFingerprint current_build() {
  BuildFingerprint f;
  f.version = STAPLESIM_VERSION;
  f.compiler = STAPLESIM_BUILD_COMPILER;
  f.flags = STAPLESIM_BUILD_FLAGS;
  // What the compiler says is in effect, whatever the flags string holds (a toolchain file or
  // CXXFLAGS can add flags CMake's variables do not show); replay refuses a recording with these.
#if defined(__FAST_MATH__)
  if (f.flags.find("-ffast-math") == std::string::npos) f.flags += " -ffast-math";
#endif
#if defined(__FMA__)
  if (f.flags.find("-mfma") == std::string::npos) f.flags += " -mfma";
#endif
  f.build_type = STAPLESIM_BUILD_TYPE;
  f.system = STAPLESIM_BUILD_SYSTEM;
  f.cpu_features = cpu_features();
  f.source_digest = STAPLESIM_SOURCE_DIGEST;
  f.importer = sim::importer_version();
  f.simd_path = sim::simd::active_path_name();
  return f;
}

}  // namespace record
