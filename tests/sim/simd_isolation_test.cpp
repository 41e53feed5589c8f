// The AVX2 path must not leak AVX instructions into code the SSE2 path runs (sim/simd_path.hpp):
// the AVX2 code is target("avx2") functions and the sim/simd_body_*.hpp bodies compiled under
// `#pragma GCC target("avx2")` in namespaces *_avx2. Were a TU built with -mavx2, or a header's
// inline function or template defined under the pragma, the linker could keep its AVX copy for every
// caller (one COMDAT per symbol) and a CPU without AVX2 would crash on the portable path. This test
// disassembles the simulation library and checks that every function with a VEX-encoded or ymm
// instruction is an avx2 one (its name contains "avx2"). Skipped without objdump or the library.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <string>

namespace {

TEST(SimdIsolation, AvxInstructionsOnlyInAvx2Functions) {
#if !defined(__x86_64__)
  GTEST_SKIP() << "x86-64 only";
#else
  const std::string lib = std::string(STAPLESIM_BINARY_DIR) + "/libstaplesim_sim.a";
  if (!std::ifstream(lib)) GTEST_SKIP() << "no " << lib;
  if (std::system("objdump --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "no objdump";
  FILE* f = popen(("objdump -d -C --no-show-raw-insn " + lib + " 2>/dev/null").c_str(), "r");
  ASSERT_NE(f, nullptr);
  std::string fn;
  std::set<std::string> leaks, avx2_funcs;
  size_t lines = 0;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, f)) {
    const std::string l(buf);
    ++lines;
    if (l.size() > 3 && l.back() == '\n' && l[l.size() - 2] == ':' && l.find(" <") != std::string::npos) {
      fn = l.substr(l.find(" <") + 2);
      continue;
    }
    const size_t tab = l.find('\t');
    if (tab == std::string::npos) continue;
    // "   addr:\tmnemonic operands": a VEX mnemonic starts with 'v' (vaddpd, vmovupd, vzeroupper ...).
    const bool vex = l.size() > tab + 1 && l[tab + 1] == 'v' && l.compare(tab + 1, 6, "verr") != 0 &&
                     l.compare(tab + 1, 4, "verw") != 0;
    if (!vex && l.find("%ymm") == std::string::npos) continue;
    if (fn.find("avx2") != std::string::npos) avx2_funcs.insert(fn);
    else leaks.insert(fn);
  }
  pclose(f);
  ASSERT_GT(lines, 10000u) << "objdump gave no disassembly";
  for (const std::string& s : leaks) ADD_FAILURE() << "AVX code outside an avx2 function: " << s;
  EXPECT_GE(avx2_funcs.size(), 5u);  // the AVX2 path is there (bending_avx2, cg_avx2, asm_avx2, pre_avx2)
#endif
}

}  // namespace
