#include "util/cpu_features.h"

#include <cpuid.h>

#include "util/error.h"

namespace adaptive {

namespace {

unsigned xcr0() {
    unsigned lo, hi;
    __asm__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return lo;
}

bool cpu_has_avx2() {
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
    const bool osxsave = (c >> 27) & 1, avx = (c >> 28) & 1;
    if (!osxsave || !avx) return false;
    // The operating system saves the YMM registers (XCR0 bits 1 and 2).
    if ((xcr0() & 0x6) != 0x6) return false;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    return (b >> 5) & 1;
}

// AVX-512 Foundation, with the opmask and ZMM registers saved by the operating system (XCR0 bits 5 to 7).
bool cpu_has_avx512() {
    if (!cpu_has_avx2()) return false;
    unsigned a, b, c, d;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    return ((b >> 16) & 1) && (xcr0() & 0xE0) == 0xE0;
}

}  // namespace

InstructionSet best_supported_instruction_set() {
    if (cpu_has_avx512()) return InstructionSet::avx512;
    return cpu_has_avx2() ? InstructionSet::avx2 : InstructionSet::baseline;
}

bool supports(InstructionSet set) {
    switch (set) {
        case InstructionSet::avx2: return cpu_has_avx2();
        case InstructionSet::avx512: return cpu_has_avx512();
        default: return true;
    }
}

std::vector<InstructionSet> supported_instruction_sets() {
    std::vector<InstructionSet> sets{InstructionSet::baseline};
    for (InstructionSet s : {InstructionSet::avx2, InstructionSet::avx512})
        if (supports(s)) sets.push_back(s);
    return sets;
}

InstructionSet parse_instruction_set(const std::string& name) {
    if (name == "auto") return InstructionSet::automatic;
    if (name == "baseline") return InstructionSet::baseline;
    if (name == "avx2") return InstructionSet::avx2;
    if (name == "avx512") return InstructionSet::avx512;
    throw InputError("settings.instruction_set", "must be 'auto', 'baseline', 'avx2' or 'avx512', not '" + name + "'");
}

const char* name_of(InstructionSet set) {
    switch (set) {
        case InstructionSet::baseline: return "baseline";
        case InstructionSet::avx2: return "avx2";
        case InstructionSet::avx512: return "avx512";
        default: return "auto";
    }
}

}  // namespace adaptive
