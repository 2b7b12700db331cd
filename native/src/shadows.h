// Hard shadows (SPEC 13; beyond the paper): the shadow-casting triangles' BVH, the shadow ray of one
// sample, and the proofs certification takes that a light's visibility is constant over a piece of
// a segment or cell.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "bvh.h"
#include "scene.h"

namespace adaptive {

class ShadowCasters {
public:
    // Over the triangles of `desc` whose casts_shadow is nonzero (all without the array), at their
    // camera-relative positions in `scene` (SPEC 2).
    ShadowCasters(const SceneDesc& desc, const Scene& scene);

    TriangleBvh bvh;
    double diagonal = 0;  // of the bounding box of every triangle of the scene
    double band = 0;      // SPEC 13's epsilon: hits closer than this to the point or the light are ignored
    // What float32 may have moved a shaded surface point off the exact point of its pixel on the
    // triangle's plane: the pad of the certificates' geometry.
    double pad = 0;
    Vec3d origin;  // the Scene::origin its positions are relative to

    // The other shadow-casting triangles that share an edge of triangle t (from corner e to corner
    // e + 1, in either direction, corners equal): neighbours[neighbour_from[3t + e] ..
    // neighbour_from[3t + e + 1]). Found once with the geometry, for the watertight test.
    std::vector<std::uint32_t> neighbour_from;
    std::vector<std::int32_t> neighbours;
};

// Whether the light is blocked at `position` on triangle `own` (SPEC 13): the first blocking
// triangle, or -1.
std::int32_t shadow_blocker(const ShadowCasters& casters, const Light& light, const Vec3& position, std::int32_t own);

// A light's visibility over the surface points of a piece (certification).
enum class ShadowState : std::uint8_t {
    lit,      // proven unblocked at every point
    blocked,  // proven blocked at every point
    unknown,  // neither proven: the light's contribution may be anything from 0 to its unshadowed value
};

// The visibility over the points of triangle `own` in the convex hull of `corners` (2: a segment on
// one row; 3: the whole triangle; 4: a quadrilateral, in order around it), points exact on the
// triangle's plane, grown by `slack` (how far clamping may move a shaded point off them).
ShadowState shadow_state(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d* corners,
                         int count, double slack, std::int32_t own);

// A light's visibility along a segment of one triangle's row of pixels (a whole run of it), found
// once for every piece of it: the stretches of the segment's parameter s (0 at its first end, 1 at
// its last) that some caster may shadow, and those a watertight set of them proves blocked, both
// for points within `margin` of the segment.
struct SegmentShadow {
    bool valid = false;  // false: too many casters to list (the pieces' own proofs decide)
    Vec3d from, along;   // the segment: from + s along
    double margin = 0;
    std::vector<std::pair<double, double>> may_block, blocked;  // blocked: disjoint, in order
    // Over the points from s0 to s1 (s0 <= s1): lit where no stretch that may block meets it, blocked
    // where one blocked stretch holds it, else unknown.
    ShadowState state(double s0, double s1) const;
    // The parameter of a point on the segment.
    double parameter(const Vec3d& p) const { return dot(p - from, along) / dot(along, along); }
};
// The casters' blocked sets that segment_shadow finds, remembered per caster and light for one
// scene (direct-mapped; a pure function of the two, so a miss only costs time).
class BlockedSetMemo {
public:
    BlockedSetMemo();
    ~BlockedSetMemo();
    struct Slots;
    std::unique_ptr<Slots> slots;
};
// The segment's shadow, over the points of triangle `own` within `slack` of the segment `ends`.
void segment_shadow(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d ends[2], double slack,
                    std::int32_t own, SegmentShadow& out, BlockedSetMemo* memo = nullptr);

// The exact point of pixel (column, row) on the triangle's plane (its unclamped barycentrics), in
// world space; false where the pixel's ray does not meet the plane in front of the eye.
bool plane_point(const Camera& camera, const Triangle& tri, int column, int row, Vec3d& out);
// How far the shading's clamped barycentrics move the point of pixel (column, row) off plane_point.
double clamp_shift(const Triangle& tri, int column, int row);

}  // namespace adaptive
