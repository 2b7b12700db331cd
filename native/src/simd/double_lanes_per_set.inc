// Compiles the lane passes of LANES_FILE (a file name in quotes) once per lane type of
// double_lanes.h: in namespaces scalar, avx2 and avx512, each with D and LANES_TARGET defined. The
// includer silences -Wmaybe-uninitialized around it and its AVX-512 callers: the AVX-512 square
// root's unused pass-through operand is deliberately undefined (GCC bug 105593).
#define LANES_TARGET inline __attribute__((always_inline))
namespace scalar {
using D = ScalarLanes;
#include LANES_FILE
}  // namespace scalar
#undef LANES_TARGET
#define LANES_TARGET inline __attribute__((target("avx2"), always_inline))
namespace avx2 {
using D = Avx2Lanes;
#include LANES_FILE
}  // namespace avx2
#undef LANES_TARGET
#define LANES_TARGET inline __attribute__((target("avx512f"), always_inline))
namespace avx512 {
using D = Avx512Lanes;
#include LANES_FILE
}  // namespace avx512
#undef LANES_TARGET
#undef LANES_FILE
