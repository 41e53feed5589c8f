// sim/bending_pair.hpp compiled with the scalar F2 (STAPLESIM_SCALAR: namespace sim::bending_scalar)
// gives the bits of the scalar hinge_psi and of the scalar loops, as the SSE2 build does
// (tests/sim/bending_pair_test.cpp runs the same cases on it).
#define STAPLESIM_SCALAR 1
#include "sim/bending_pair.hpp"
#undef STAPLESIM_SCALAR
#if defined(STAPLESIM_F2_SSE2)
#error "the scalar F2 is wanted here: sim/simd_pair.hpp was included before STAPLESIM_SCALAR"
#endif

#define BENDING_PAIR_SUITE BendingPairScalar
#include "bending_pair_cases.hpp"
