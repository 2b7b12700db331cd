#include "settings.h"

#include <cmath>

#include "util/error.h"

namespace adaptive {

Mode parse_mode(const std::string& name) {
    if (name == "phong") return Mode::phong;
    if (name == "adaptive_1d") return Mode::adaptive_1d;
    if (name == "adaptive_2d") return Mode::adaptive_2d;
    throw InputError("settings.mode", "unknown mode '" + name + "' (expected 'phong', 'adaptive_1d' or 'adaptive_2d')");
}

ThresholdOn parse_threshold_on(const std::string& name) {
    if (name == "final") return ThresholdOn::final_colour;
    if (name == "per_light") return ThresholdOn::per_light;
    throw InputError("settings.threshold_on", "unknown value '" + name + "' (expected 'final' or 'per_light')");
}

Span parse_span(const std::string& name) {
    if (name == "triangle") return Span::triangle;
    if (name == "surface") return Span::surface;
    throw InputError("settings.span", "unknown value '" + name + "' (expected 'triangle' or 'surface')");
}

const char* name_of(Mode mode) {
    switch (mode) {
        case Mode::phong: return "phong";
        case Mode::adaptive_1d: return "adaptive_1d";
        default: return "adaptive_2d";
    }
}
const char* name_of(ThresholdOn on) { return on == ThresholdOn::final_colour ? "final" : "per_light"; }
const char* name_of(Span span) { return span == Span::triangle ? "triangle" : "surface"; }

void validate(const Settings& s) {
    if (s.sample_distance < 0 || s.sample_distance > 1024)
        throw InputError("settings.sample_distance", "must lie in [1, 1024], or be 0 (no regular samples) with certify");
    if (s.sample_distance == 0 && !s.certify)
        throw InputError("settings.sample_distance",
                         "0 (no regular samples) needs certify: without it nothing sees between a run's ends");
    if (!std::isfinite(s.threshold) || s.threshold < 0.f)
        throw InputError("settings.threshold", "must be finite and non-negative");
    if (s.max_subdivisions && (*s.max_subdivisions < 0 || *s.max_subdivisions > 30))
        throw InputError("settings.max_subdivisions", "must lie in [0, 30], or be None for log2(sample_distance)");
    if (!std::isfinite(s.cull_tolerance) || s.cull_tolerance < 0.f || s.cull_tolerance >= 1.f)
        throw InputError("settings.cull_tolerance", "must lie in [0, 1)");
    if (!supports(s.instruction_set))
        throw InputError("settings.instruction_set", std::string(name_of(s.instruction_set)) + " is not supported by this CPU");
    if (s.threads < 0 || s.threads > 1024) throw InputError("settings.threads", "must lie in [0, 1024] (0: all cores)");
    if (s.budget && !(std::isfinite(*s.budget) && *s.budget >= 1.0))
        throw InputError("settings.budget", "must be a finite cost ratio of at least 1, or None");
    if (s.pipe.latency < 0 || s.pipe.latency > 1000000) throw InputError("settings.hardware.latency", "must lie in [0, 1000000]");
    if (s.pipe.interval < 1 || s.pipe.interval > 1000000) throw InputError("settings.hardware.interval", "must lie in [1, 1000000]");
    if (s.pipe.pipes < 1 || s.pipe.pipes > 4096) throw InputError("settings.hardware.pipes", "must lie in [1, 4096]");
}

int cell_size(const Settings& s) { return s.sample_distance > 0 ? s.sample_distance : cell_without_grid; }

int subdivision_levels(const Settings& s) {
    if (s.max_subdivisions) return *s.max_subdivisions;
    if (s.sample_distance == 0 && s.mode != Mode::adaptive_2d) return 30;
    const int span = s.mode == Mode::adaptive_2d ? cell_size(s) : s.sample_distance;
    int levels = 0;
    while ((1 << levels) < span) ++levels;
    return levels;
}

}  // namespace adaptive
