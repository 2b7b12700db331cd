// Instruction sets the core can run its vector code with, and which ones this CPU offers. Every
// set gives the same bytes: the vector paths run the same IEEE operations in the same order.
#pragma once

#include <string>
#include <vector>

namespace adaptive {

enum class InstructionSet { automatic, baseline, avx2, avx512 };

// The widest set this CPU and its operating system support (asked of CPUID and XGETBV each call).
InstructionSet best_supported_instruction_set();
bool supports(InstructionSet set);
// The sets this CPU supports, narrowest first (baseline always).
std::vector<InstructionSet> supported_instruction_sets();

InstructionSet parse_instruction_set(const std::string& name);
const char* name_of(InstructionSet set);

// Of one routine's builds for baseline x86-64, AVX2 and AVX-512, the one for `set`.
template <typename Fn>
Fn for_instruction_set(InstructionSet set, Fn baseline, Fn avx2, Fn avx512) {
    return set == InstructionSet::avx512 ? avx512 : set == InstructionSet::avx2 ? avx2 : baseline;
}

}  // namespace adaptive
