// Certified interpolation (SPEC 4.1; beyond the paper): a conservative bound, from cones of N, V, L
// and M and from distance ranges (the paper's 2.2 bounding cones, applied to a segment or cell
// instead of a triangle), on the range of a channel over the surface points it would fill.
#pragma once

#include <cstdint>
#include <vector>

#include "scene.h"

namespace adaptive {

struct FrameContext;

// The surface points of one triangle that a segment or cell involves: they lie in the convex hull
// of these barycentric points (position and normal are affine in the barycentrics).
struct PatchHull {
    static constexpr int capacity = 8;
    double b[capacity][3];
    int count = 0;
    bool valid = true;  // false when some point could not be placed (behind the eye, edge-on)

    // The perspective-correct barycentrics of a pixel centre, unclamped: the exact point on the
    // triangle's plane, inside the triangle or not.
    void add_pixel(const Triangle& tri, int column, int row);
    // The point surface_point() shades at a pixel centre: barycentrics clamped into the triangle.
    void add_shaded(const Triangle& tri, int column, int row);
    // Both of the above; the shaded point only where clamping moves it (elsewhere the two agree to
    // double rounding, far inside the bound's position slack).
    void add_pixel_and_shaded(const Triangle& tri, int column, int row);
    void add(const double point[3]);
};

// A channel's interval over a segment or cell, per RGB channel, in the units the threshold test
// compares: the clamped colour, or in per-light mode the light's contribution clamped to 1.
struct ChannelInterval {
    double lo[3] = {1e300, 1e300, 1e300};
    double hi[3] = {-1e300, -1e300, -1e300};

    void unite(const ChannelInterval& o);
};

// The most an interpolated value lying in [low, high] (per RGB channel) can differ from a value of
// the channel in `range`: the error bound of SPEC 4.1 for pixels filled from such values.
double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high);

// How far the first bound may miss before a finer one is tried: each part of a segment or cell split
// in k has about 1/k of its range, so beyond this factor a finer bound rarely succeeds.
constexpr double refine_factor = 3.0;

// Channel c (the final colour, or light c in per-light mode) of triangle t over the hull's points.
ChannelInterval bound_channel(const FrameContext& ctx, int c, std::int32_t t, const PatchHull& hull);

// The range of channel c over the whole of triangle t, remembered per worker (direct-mapped; a pure
// function of (t, c) within a frame, so a miss only costs time). Every point the shading takes on t
// lies in the hull of its corners, so this range holds for any piece of t: a cheap first
// certificate, tried before the pieces' own bounds.
class TriangleRanges {
public:
    const ChannelInterval& range(const FrameContext& ctx, int c, std::int32_t t);

private:
    struct Slot {
        std::int64_t key = -1;
        ChannelInterval range;
    };
    static constexpr std::size_t slot_count = 1024;
    std::vector<Slot> slots_ = std::vector<Slot>(slot_count);
};

// The largest error a channel's interpolation may have: the threshold, or in per-light mode its
// share threshold / lights (the lights' errors add up in the final colour).
float allowed_error(const FrameContext& ctx);

}  // namespace adaptive
