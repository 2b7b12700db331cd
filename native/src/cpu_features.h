// Instruction sets the core can run its vector code with, and which ones this CPU offers. Every
// set gives the same bytes: the vector paths run the same IEEE operations in the same order.
#pragma once

#include <string>

namespace adaptive {

enum class InstructionSet { automatic, baseline, avx2 };

// The widest set this CPU and its operating system support (asked of CPUID and XGETBV each call).
InstructionSet best_supported_instruction_set();
bool supports(InstructionSet set);

InstructionSet parse_instruction_set(const std::string& name);
const char* name_of(InstructionSet set);

}  // namespace adaptive
