#include "hardware_model.h"

#include <algorithm>
#include <limits>
#include <queue>
#include <string>

#include "util/error.h"

namespace adaptive {

void validate_pipe_samples(const std::vector<PipeSample>& samples) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
        const PipeSample& s = samples[i];
        const std::string field = "samples[" + std::to_string(i) + "]";
        const long long earlier = static_cast<long long>(i);
        if ((s.left < 0) != (s.right < 0) || s.left >= earlier || s.right >= earlier)
            throw InputError(field, "left and right must both be -1 or name earlier samples");
        if (s.span < 0 || s.work < 0 || s.row < 0) throw InputError(field, "span, row and work must be non-negative");
    }
}


namespace {

// The figures that follow from the cycles, the evaluations and the per-pixel work.
void derive_figures(PipeReport& report) {
    const PipeParameters& p = report.parameters;
    const double pipe_clocks = double(report.cycles) * p.pipes;
    report.pipe_utilization = pipe_clocks > 0 ? double(report.evaluations) / pipe_clocks : 0.0;
    report.fps_at_clock = report.cycles > 0 ? p.clock_hz / double(report.cycles) : 0.0;
    report.pipes_for_phong_at_same_fps =
        report.cycles > 0 ? (report.phong_cycles + report.cycles - 1) / report.cycles : 0;
    report.gates = p.gates_per_pipe * p.pipes;
}

}  // namespace

PipeReport per_pixel_pipe(std::int64_t evaluations, const PipeParameters& parameters, std::int64_t phong_work) {
    PipeReport report;
    report.parameters = parameters;
    report.evaluations = evaluations;
    report.cycles = (evaluations + parameters.pipes - 1) / parameters.pipes + (evaluations > 0 ? parameters.latency : 0);
    report.phong_cycles = phong_work;
    derive_figures(report);
    return report;
}

namespace {

// Who waits for whom: each adaptive sample on its two neighbours. The samples that wait for i are
// children[child_start[i] .. child_start[i + 1]); waiting[i] counts what i still waits for.
struct Dependents {
    std::vector<std::int32_t> child_start, children;
    std::vector<std::uint8_t> waiting;
};

Dependents dependents_of(const std::vector<PipeSample>& samples) {
    const std::size_t n = samples.size();
    Dependents d;
    std::vector<std::int32_t>& child_start = d.child_start;
    std::vector<std::int32_t>& children = d.children;
    child_start.assign(n + 1, 0), d.waiting.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i)
        if (samples[i].left >= 0) {
            ++child_start[std::size_t(samples[i].left) + 1];
            ++child_start[std::size_t(samples[i].right) + 1];
            d.waiting[i] = 2;
        }
    for (std::size_t i = 0; i < n; ++i) child_start[i + 1] += child_start[i];
    children.resize(std::size_t(child_start[n]));
    std::vector<std::int32_t> fill(child_start.begin(), child_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
        if (samples[i].left >= 0) {
            children[std::size_t(fill[std::size_t(samples[i].left)]++)] = std::int32_t(i);
            children[std::size_t(fill[std::size_t(samples[i].right)]++)] = std::int32_t(i);
        }
    return d;
}

// The scheduler, clock by clock: base samples enter in order, one per `interval`; adaptive ones
// once both neighbours have left the pipe, earliest first. Each clock issues `pipes` light
// evaluations. Fills issue and exit per sample and the report's evaluations, stalls and order.
void schedule(const std::vector<PipeSample>& samples, const PipeParameters& parameters, Dependents& deps,
              std::vector<std::int64_t>& issue, std::vector<std::int64_t>& exit, PipeReport& report) {
    const std::size_t n = samples.size();
    const std::int64_t latency = parameters.latency;
    std::vector<std::int32_t> base;
    for (std::size_t i = 0; i < n; ++i)
        if (samples[i].left < 0) base.push_back(std::int32_t(i));

    using Ready = std::pair<std::int64_t, std::int32_t>;  // (ready clock, sample): earliest first, then in order
    std::priority_queue<Ready, std::vector<Ready>, std::greater<Ready>> ready;
    auto finish = [&](std::int32_t i, std::int64_t last_clock) {
        exit[std::size_t(i)] = samples[std::size_t(i)].work > 0 ? last_clock + latency : last_clock;
        for (std::int32_t k = deps.child_start[std::size_t(i)]; k < deps.child_start[std::size_t(i) + 1]; ++k) {
            const std::int32_t c = deps.children[std::size_t(k)];
            if (--deps.waiting[std::size_t(c)] == 0) {
                const PipeSample& s = samples[std::size_t(c)];
                ready.push({std::max(exit[std::size_t(s.left)], exit[std::size_t(s.right)]), c});
            }
        }
    };

    std::int64_t t = 0, base_available = 0;
    std::size_t next_base = 0, finished = 0;
    std::int32_t current = -1;
    std::int64_t current_left = 0;
    report.issue_order.reserve(n);
    while (finished < n) {
        std::int64_t slots = parameters.pipes;
        bool issued = false;
        for (;;) {
            if (current >= 0) {
                const std::int64_t take = std::min(slots, current_left);
                current_left -= take;
                slots -= take;
                report.evaluations += take;
                issued |= take > 0;
                if (current_left > 0) break;  // the rest of its lights next clock
                finish(current, t);
                ++finished;
                current = -1;
                continue;
            }
            if (slots == 0) break;
            if (next_base < base.size() && base_available <= t) {
                current = base[next_base++];
                base_available = t + parameters.interval;
            } else if (!ready.empty() && ready.top().first <= t) {
                current = ready.top().second;
                ready.pop();
            } else {
                break;
            }
            issue[std::size_t(current)] = t;
            report.issue_order.push_back(current);
            current_left = samples[std::size_t(current)].work;
        }
        if (finished == n) break;
        if (!issued && current < 0) {
            // Nothing can enter now: jump to the next delivery or the next adaptive sample's readiness.
            std::int64_t next = std::numeric_limits<std::int64_t>::max();
            if (next_base < base.size()) next = std::min(next, base_available);
            if (!ready.empty()) next = std::min(next, ready.top().first);
            if (next == std::numeric_limits<std::int64_t>::max() || next <= t) next = t + 1;
            report.stall_cycles += next - t;
            t = next;
        } else {
            ++t;
        }
    }
}

// The sample buffer holds a sample from its result until its span has all of its samples: the most
// it holds at once.
std::int64_t sample_buffer_peak(const std::vector<PipeSample>& samples, const std::vector<std::int64_t>& exit) {
    const std::size_t n = samples.size();
    std::vector<std::int64_t> span_done;
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t s = std::size_t(samples[i].span);
        if (s >= span_done.size()) span_done.resize(s + 1, -1);
        span_done[s] = std::max(span_done[s], exit[i]);
    }
    std::vector<std::pair<std::int64_t, int>> events;
    events.reserve(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        events.push_back({exit[i], +1});
        events.push_back({span_done[std::size_t(samples[i].span)] + 1, -1});
    }
    std::sort(events.begin(), events.end());
    std::int64_t held = 0, peak = 0;
    for (const auto& e : events) {
        held += e.second;
        peak = std::max(peak, held);
    }
    return peak;
}

// The row with the most adaptive samples (the first of those); samples is not empty.
int busiest_row(const std::vector<PipeSample>& samples) {
    std::vector<std::int64_t> adaptive_in_row;
    for (const PipeSample& s : samples) {
        if (std::size_t(s.row) >= adaptive_in_row.size()) adaptive_in_row.resize(std::size_t(s.row) + 1, 0);
        adaptive_in_row[std::size_t(s.row)] += s.left >= 0;
    }
    return int(std::max_element(adaptive_in_row.begin(), adaptive_in_row.end()) - adaptive_in_row.begin());
}

}  // namespace

PipeReport simulate_pipe(const std::vector<PipeSample>& samples, const PipeParameters& parameters,
                         std::int64_t phong_work, int timeline_row) {
    PipeReport report;
    report.parameters = parameters;
    const std::size_t n = samples.size();
    Dependents deps = dependents_of(samples);
    std::vector<std::int64_t> issue(n, -1), exit(n, -1);
    schedule(samples, parameters, deps, issue, exit, report);

    for (std::size_t i = 0; i < n; ++i) report.cycles = std::max(report.cycles, exit[i]);
    report.phong_cycles = phong_work;
    derive_figures(report);
    report.sample_buffer_peak = sample_buffer_peak(samples, exit);

    if (timeline_row < 0 && !samples.empty()) timeline_row = busiest_row(samples);
    report.timeline_row = timeline_row;
    for (std::size_t i = 0; i < n; ++i)
        if (samples[i].row == timeline_row)
            report.timeline.push_back({issue[i], exit[i], samples[i].x, samples[i].work, samples[i].kind});
    return report;
}

}  // namespace adaptive
