// Hardware model (SPEC 10; paper section 3): the frame's actual samples through the Sample
// Generation Unit, the Adaptive Sample Unit's scheduler and the DirectPhong lighting pipe.
#pragma once

#include <cstdint>
#include <vector>

#include "sample_generation.h"

namespace adaptive {

struct PipeParameters {
    int latency = 36;   // clocks from a sample's last evaluation entering the pipe to its result (DirectPhong)
    int interval = 4;   // the generator delivers one regular or edge sample every `interval` clocks
    int pipes = 1;      // lighting pipes, each taking one (sample, light) evaluation per clock
    double clock_hz = 80e6;
    double gates_per_pipe = 180e3;
};

// One sample of the frame, in the order the generator walks the frame (rows top down, spans left to
// right). An adaptive sample depends on the two samples it lies between.
struct PipeSample {
    std::int32_t span = 0;   // samples of one span are interpolated together
    std::int32_t x = 0;      // column (for the timeline)
    std::int32_t row = 0;
    std::int32_t left = -1;  // adaptive: the indices of the samples it lies between; -1 for edge or regular
    std::int32_t right = -1;
    std::int32_t work = 1;   // (sample, light) evaluations it needs
    std::uint8_t kind = class_regular;  // SampleClass: edge, regular or adaptive
};

struct PipeEvent {
    std::int64_t issue = 0, exit = 0;  // clock its first evaluation entered the pipe; clock its result left
    std::int32_t x = 0, work = 0;
    std::uint8_t kind = 0;
};

struct PipeReport {
    std::int64_t cycles = 0;          // the frame on the pipes: until the last result leaves
    std::int64_t phong_cycles = 0;    // per-pixel Phong of the frame on one pipe: pixels x lights
    std::int64_t evaluations = 0;
    std::int64_t stall_cycles = 0;    // clocks no pipe took an evaluation while work remained
    std::int64_t sample_buffer_peak = 0;
    double pipe_utilization = 0;      // evaluations / (cycles x pipes)
    double fps_at_clock = 0;
    std::int64_t pipes_for_phong_at_same_fps = 0;
    double gates = 0;
    PipeParameters parameters;
    int timeline_row = -1;            // the scanline whose samples `timeline` lists
    std::vector<PipeEvent> timeline;
    std::vector<std::int64_t> issue_order;  // sample indices in the order they entered the pipe
};

// Simulates the schedule: each clock offers one evaluation slot per pipe; a delivered edge or
// regular sample goes first, free slots take ready adaptive samples (earliest ready first), and an
// adaptive sample is ready once both samples it lies between have left the pipe. The generator
// delivers a sample `interval` clocks after the previous one entered the pipe. `phong_work` is
// covered pixels x lights; `timeline_row` (-1: the row with the most adaptive samples) picks the
// scanline to list.
// Throws InputError naming the first sample ("samples[i]") whose dependencies or counts are impossible.
void validate_pipe_samples(const std::vector<PipeSample>& samples);

PipeReport simulate_pipe(const std::vector<PipeSample>& samples, const PipeParameters& parameters,
                         std::int64_t phong_work, int timeline_row = -1);

// Per-pixel Phong on the pipes: every evaluation back to back, with no generator in between, and
// one latency to drain.
PipeReport per_pixel_pipe(std::int64_t evaluations, const PipeParameters& parameters, std::int64_t phong_work);

}  // namespace adaptive
