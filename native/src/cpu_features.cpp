#include "cpu_features.h"

#include <cpuid.h>

#include "scene.h"

namespace adaptive {

namespace {

bool cpu_has_avx2() {
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
    const bool osxsave = (c >> 27) & 1, avx = (c >> 28) & 1;
    if (!osxsave || !avx) return false;
    // The operating system saves the YMM registers (XCR0 bits 1 and 2).
    unsigned lo, hi;
    __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    if ((lo & 0x6) != 0x6) return false;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    return (b >> 5) & 1;
}

}  // namespace

InstructionSet best_supported_instruction_set() {
    return cpu_has_avx2() ? InstructionSet::avx2 : InstructionSet::baseline;
}

bool supports(InstructionSet set) {
    return set != InstructionSet::avx2 || cpu_has_avx2();
}

InstructionSet parse_instruction_set(const std::string& name) {
    if (name == "auto") return InstructionSet::automatic;
    if (name == "baseline") return InstructionSet::baseline;
    if (name == "avx2") return InstructionSet::avx2;
    throw InputError("settings.instruction_set", "must be 'auto', 'baseline' or 'avx2', not '" + name + "'");
}

const char* name_of(InstructionSet set) {
    switch (set) {
        case InstructionSet::baseline: return "baseline";
        case InstructionSet::avx2: return "avx2";
        default: return "auto";
    }
}

}  // namespace adaptive
