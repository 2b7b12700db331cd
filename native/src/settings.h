// Render settings (SPEC 7) and their validation.
#pragma once

#include <optional>
#include <string>

#include "util/cpu_features.h"
#include "hardware_model.h"

namespace adaptive {

enum class Mode { phong, adaptive_1d, adaptive_2d };
enum class ThresholdOn { final_colour, per_light };
enum class Span { triangle, surface };

struct Settings {
    Mode mode = Mode::adaptive_1d;
    int sample_distance = 16;
    float threshold = 0.085f;
    ThresholdOn threshold_on = ThresholdOn::final_colour;
    Span span = Span::triangle;
    std::optional<int> max_subdivisions;  // unset: ceil(log2(sample_distance))
    bool local_lighting = true;
    float cull_tolerance = 1.f / 512.f;
    int threads = 0;  // 0: all cores
    bool highlight_guard = false;
    bool certify = false;          // SPEC 4.1: interpolate only where a bound proves the range <= threshold
    bool shadows = true;           // SPEC 13: false traces no shadow ray, whatever the lights' `shadow` say
    std::optional<double> budget;  // target cost_ratio
    bool hardware_model = false;   // SPEC 10: run the model only when asked (settings["hardware"])
    PipeParameters pipe;           // its parameters
    // The vector code's instruction set: auto picks the widest this CPU has. Every one gives the
    // same bytes; a set the CPU lacks is refused.
    InstructionSet instruction_set = InstructionSet::automatic;
};

// The names callers use, both ways.
Mode parse_mode(const std::string& name);
ThresholdOn parse_threshold_on(const std::string& name);
Span parse_span(const std::string& name);
const char* name_of(Mode mode);
const char* name_of(ThresholdOn on);
const char* name_of(Span span);

// Throws InputError naming the first impossible setting.
void validate(const Settings& settings);

// The 2D cell (tile) size: sample_distance, or without the regular grid (sample_distance 0, SPEC
// 4.1) the cell the certificate starts from.
constexpr int cell_without_grid = 64;
int cell_size(const Settings& settings);

// max_subdivisions, or its default: the levels that take a gap of sample_distance (2D: a cell) down
// to 1; without the regular grid in 1D, as many as a row can need.
int subdivision_levels(const Settings& settings);

}  // namespace adaptive
