// Sample generation (SPEC 1.4, 4; paper 2.1): runs, edge and regular samples, and adaptive
// samples by binary subdivision.
#pragma once

#include <cstdint>
#include <vector>

#include "util/id_rows.h"
#include "util/vector_math.h"

namespace adaptive {

enum SampleClass : std::uint8_t {
    class_background = 0,
    class_edge = 1,
    class_regular = 2,
    class_adaptive = 3,
    class_interpolated = 4,
};

// A maximal horizontal run of pixels [first, last] on one row that shades as one span.
struct Run {
    int first, last;
};

// Splits a row of visible-triangle ids into runs, over [begin, end) (the row's covered extent: no
// covered pixel lies outside it); `continues(a, b)` says whether a run may go on from triangle a
// into the pixel of triangle b (always false for a != b with span=triangle).
template <typename Continues>
void find_runs(const std::int32_t* ids, int begin, int end, Continues&& continues, std::vector<Run>& runs) {
    runs.clear();
    const int width = end;
    for (int x = next_covered(ids, begin, width); x < width; x = next_covered(ids, x, width)) {
        const int first = x;
        int last = end_of_triangle(ids, x, width) - 1;
        while (last + 1 < width && ids[last + 1] >= 0 && continues(ids[last], ids[last + 1]))
            last = end_of_triangle(ids, last + 1, width) - 1;
        runs.push_back({first, last});
        x = last + 1;
    }
}

// The run's edge samples (its ends) and regular samples, in increasing order; their classes go
// into `classes` (indexed by column). Regular candidates are the columns that are multiples of
// `step`; `is_regular(x)` keeps those that are (multiples of the sample distance, or of the
// highlight guard's shorter distance on guarded triangles).
template <typename IsRegular>
void base_samples(const Run& run, int step, IsRegular&& is_regular, std::vector<int>& positions,
                  std::uint8_t* classes) {
    positions.clear();
    positions.push_back(run.first);
    classes[run.first] = class_edge;
    for (int x = (run.first / step + 1) * step; x < run.last; x += step) {
        if (!is_regular(x)) continue;
        positions.push_back(x);
        classes[x] = class_regular;
    }
    if (run.last != run.first) {
        positions.push_back(run.last);
        classes[run.last] = class_edge;
    }
}

// A gap between two computed samples waiting for its threshold test.
struct Gap {
    int left, right, level;
};

// What a subdivision added: samples, and how many of those splits certification alone asked for.
struct Subdivision {
    int added = 0;
    int certify_splits = 0;
};

// Binary subdivision (paper 2.1.2) of every gap between neighbouring positions: where the two
// values differ by more than `threshold`, the midpoint is sampled by `sample(x, gap)` (which stores
// values[x]) and both halves are tested again, at most `levels` deep. With `certify` (SPEC 4.1), a
// gap that passes that test is split all the same, at any depth, until `certified(left, right)`
// proves it may be interpolated or its ends are neighbours; without `split_on_difference` (SPEC
// 4.2) the certificate alone decides, and certify_splits counts the splits the test would not make.
template <typename Sample, typename Certified>
Subdivision subdivide(const std::vector<int>& positions, int levels, float threshold, const Vec3* values,
                      std::vector<Gap>& stack, bool certify, bool split_on_difference, Sample&& sample,
                      Certified&& certified) {
    Subdivision result;
    // Whether gap g is split (its test, and the certificate where asked for).
    const auto splits = [&](const Gap& g) {
        if (g.right - g.left < 2) return false;
        const bool differs = g.level < levels && max_abs_difference(values[g.left], values[g.right]) > threshold;
        if (differs && split_on_difference) return true;
        if (!certify || certified(g.left, g.right)) return differs && !certify;
        if (!differs) ++result.certify_splits;
        return true;
    };
    // Depth first, the last gap first: the order of a stack that held every gap. Most gaps are not
    // split; those never enter it.
    stack.clear();
    for (std::size_t i = positions.size(); i-- > 1;) {
        const Gap first{positions[i - 1], positions[i], 0};
        if (!splits(first)) continue;
        stack.push_back(first);
        while (!stack.empty()) {
            const Gap g = stack.back();
            stack.pop_back();
            if (g.level > 0 && !splits(g)) continue;  // the first was tested above
            const int middle = (g.left + g.right) / 2;
            sample(middle, g);
            ++result.added;
            stack.push_back({g.left, middle, g.level + 1});
            stack.push_back({middle, g.right, g.level + 1});
        }
    }
    return result;
}

}  // namespace adaptive
