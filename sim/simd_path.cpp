#include "sim/simd_path.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace sim::simd {

namespace {

constexpr int kUnset = -1;
std::atomic<int> g_override{kUnset};
std::atomic<int> g_resolved{kUnset};

bool cpu_has_avx2() {
#if defined(__x86_64__) && !defined(STAPLESIM_SCALAR)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("avx");
#else
  return false;
#endif
}

}  // namespace

const char* path_name(Path p) {
  switch (p) {
    case Path::avx2:
      return "avx2";
    case Path::portable:
    default:
#if defined(__SSE2__) && !defined(STAPLESIM_SCALAR)
      return "sse2";
#else
      return "scalar";
#endif
  }
}

bool path_available(Path p) {
  if (p == Path::portable) return true;
  if (p == Path::avx2) return cpu_has_avx2();
  return false;
}

Path best_path() { return path_available(Path::avx2) ? Path::avx2 : Path::portable; }

Path resolve_path(const char* e, std::string_view* warning_out) {
  static thread_local std::string msg;
  msg.clear();
  Path out = best_path();
  if (e && *e && std::strcmp(e, "auto") != 0) {
    if (std::strcmp(e, path_name(Path::portable)) == 0) out = Path::portable;
    else if (std::strcmp(e, "avx2") == 0 && path_available(Path::avx2)) out = Path::avx2;
    else if (std::strcmp(e, "avx2") == 0)
      msg = std::string("staplesim: environment variable STAPLESIM_SIMD=") + e +
            ": this CPU has no AVX2: using " + path_name(out) + "\n";
    else
      msg = std::string("staplesim: environment variable STAPLESIM_SIMD=") + e + " is not auto, " +
            path_name(Path::portable) + " or avx2: using " + path_name(out) + "\n";
  }
  if (warning_out) *warning_out = msg;
  return out;
}

Path active_path() {
  const int o = g_override.load(std::memory_order_relaxed);
  if (o != kUnset) return static_cast<Path>(o);
  int r = g_resolved.load(std::memory_order_relaxed);
  if (r == kUnset) {
    std::string_view w;
    const Path p = resolve_path(std::getenv("STAPLESIM_SIMD"), &w);
    int expected = kUnset;
    // Said once per process (the path never changes the result, so the run goes on).
    if (g_resolved.compare_exchange_strong(expected, static_cast<int>(p)) && !w.empty())
      std::fputs(std::string(w).c_str(), stderr);
    r = g_resolved.load(std::memory_order_relaxed);
  }
  return static_cast<Path>(r);
}

void set_path_override(Path p) { g_override.store(static_cast<int>(path_available(p) ? p : Path::portable)); }
void clear_path_override() { g_override.store(kUnset); }

}  // namespace sim::simd
