// Certified interpolation (SPEC 4.1; beyond the paper): a conservative bound, from cones of N, V, L
// and M and from distance ranges (the paper's 2.2 bounding cones, applied to a segment or cell
// instead of a triangle), on the range of a channel over the surface points it would fill.
#pragma once

#include <cstdint>
#include <vector>

#include "scene.h"
#include "shadows.h"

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
// compares: the clamped colour, or in per-light mode the light's contribution clamped to 1. Where
// channels are lit in two parts (SPEC 12), lo and hi bound the part A and specular_lo and
// specular_hi the part S, unclamped.
struct ChannelInterval {
    double lo[3] = {1e300, 1e300, 1e300};
    double hi[3] = {-1e300, -1e300, -1e300};
    double specular_lo[3] = {1e300, 1e300, 1e300};
    double specular_hi[3] = {-1e300, -1e300, -1e300};

    void unite(const ChannelInterval& o);
};

// The most an interpolated value lying in [low, high] (per RGB channel) can differ from a value of
// the channel in `range`: the error bound of SPEC 4.1 for pixels filled from such values.
double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high);
// The same for a channel in two parts: interpolated A in [low, high], S in [specular_low,
// specular_high]. The pixel's error is at most T |dA| + |dS| <= |dA| + |dS| (0 <= T <= 1), per RGB channel.
double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high, const Vec3& specular_low,
                       const Vec3& specular_high);

// The least worst_deviation any range can give against an interpolation lying in [low, high]: per
// channel (hi - low) + (high - lo) is at least high - low, so the larger term is at least half the
// interpolation's widest channel. (With parts, the sum of the parts' floors.)
double least_deviation(const Vec3& low, const Vec3& high);

// How far the first bound may miss before a finer one is tried: each part of a segment or cell split
// in k has about 1/k of its range, so beyond this factor a finer bound rarely succeeds.
constexpr double refine_factor = 3.0;

// A cone in the form the passes over lights take it: all unit vectors within an angle r of the axis,
// as cos r and sin r; `all`: every direction.
struct ConeLanes {
    double x, y, z, cos_r, sin_r;
    bool all;
};

// Surface points for a bound, in world space, with their (unnormalised) normals: a hull's points on
// one triangle, or the corners of several triangles of one material (every point such a triangle
// shades lies in the hull of its corners, its normal a positive blend of theirs).
struct SurfacePoints {
    static constexpr int capacity = 24;
    int count = 0;
    bool valid = true;  // false when some point could not be placed
    double scale = 0;   // the largest coordinate of the corners the points blend
    std::vector<Vec3d> position = std::vector<Vec3d>(capacity), normal = std::vector<Vec3d>(capacity);
};

// What every light's bound shares: the points in world space, the ball around them, the float32
// position error, and the cones of N and of M (V reflected about N).
struct HullGeometry {
    static constexpr int paired = 8;  // N.L from pairs of points (below) for up to this many points
    int n = 0;
    double px[SurfacePoints::capacity], py[SurfacePoints::capacity], pz[SurfacePoints::capacity];
    double cx = 0, cy = 0, cz = 0, spread = 0;
    double position_error = 0;
    bool placed = false;
    ConeLanes N, M;
    // The points' unit normals and the least cosine between them and N's axis (> 0): every normal
    // the hull produces is the normalised sum of a positive blend of them. Set when `pairs`.
    bool pairs = false;
    double nx[paired], ny[paired], nz[paired];
    double normal_least = 0;
    // M.L from quadruples of points (below) for up to this many points: the points' unit view
    // vectors, the least cosine between them and V's axis, V's float error (the pad of its cone),
    // normal_view[j][a], the cosine between normal j and view vector a, and of the cosines between
    // normals j and k, the inverses and 1 / least - 1. Set when `quadruples`.
    static constexpr int quadrupled = 3;
    bool quadruples = false;
    double vx[quadrupled], vy[quadrupled], vz[quadrupled];
    double view_least = 0, view_pad = 0;
    double normal_view[quadrupled][quadrupled];
    double normal_inverse[quadrupled][quadrupled];
    double normal_spread = 0;
    bool specular = true;  // some light of the block being bounded has its specular lit: M.L is read
};

// The frame's lights as arrays (structure of arrays), in double, padded to whole blocks.
struct CertifierLights {
    std::vector<double> x, y, z;                 // position
    std::vector<double> sun_x, sun_y, sun_z;     // sun: towards the light
    std::vector<double> spot_x, spot_y, spot_z;  // spot axis
    std::vector<double> k0, k1, k2;
    std::vector<double> position_error;          // what float32 may add to a difference with the position
    std::vector<double> sun;                     // 1: a sun
    std::vector<std::uint8_t> block_has_cone;    // per block of LightRanges::block lights
};

// Per light of a block, over a hull: the attenuation's range, and the cosine ranges of the spot
// angle, N.L and M.L.
struct LightRanges {
    static constexpr int block = 8;
    double att_lo[block], att_hi[block], spot_lo[block], spot_hi[block];
    double nl_lo[block], nl_hi[block], ml_lo[block], ml_hi[block];
};

// One worker's certification bounds. The light part of a bound runs eight lights at a time with the
// frame's instruction set, in the same operations and order for every set.
class Certifier {
public:
    explicit Certifier(const FrameContext& ctx);
    // Channel c (the final colour, or light c in per-light mode) of triangle t over the hull's points.
    ChannelInterval bound(int c, std::int32_t t, const PatchHull& hull);
    // The same over every point of triangles[0, count), which share one material: from the hull of
    // all their corners. False where that says nothing (materials differ, too many corners).
    bool group_bound(int c, const std::int32_t* triangles, int count, ChannelInterval& range);
    // One bound over several pieces, pieces[i] the hull of points on triangles[i] (one material): from
    // the hull of all their points. False where that says nothing (materials differ, too many points).
    bool pieces_bound(int c, const std::int32_t* triangles, const PatchHull* pieces, int count, ChannelInterval& range);
    // The range of channel c over the whole of triangle t, remembered (direct-mapped; a pure function
    // of (t, c) within a frame, so a miss only costs time). Every point the shading takes on t lies
    // in the hull of its corners, so this range holds for any piece of t: a cheap first certificate,
    // tried before the pieces' own bounds.
    const ChannelInterval& triangle_range(int c, std::int32_t t);
    // Unites into `range` the remembered ranges of the quarters of t (its midpoints cut it in four)
    // that hold the segment from barycentrics `from` to `to` (unclamped): those of its ends, and the
    // middle one between two corner ones (their union is convex). An end outside t (a snapping
    // step) takes the whole triangle's range.
    void unite_quarters(int c, std::int32_t t, const double from[3], const double to[3], ChannelInterval& range);
    // Whether triangle_range(c, t) is remembered (then it costs nothing).
    bool remembers_triangle(int c, std::int32_t t) const;
    // Per-light mode (SPEC 4.1): light c's share of the threshold on triangle t. Half the threshold
    // is split evenly among the lights, half by how much each light's contribution can vary over the
    // triangle (the width of its triangle_range): the shares add up to t at every pixel, and a
    // light that barely varies there leaves its share to those that do. Remembered per triangle.
    double light_share(int c, std::int32_t t);
    // SPEC 13: the lights' visibility over the points the following bounds cover (per light; null:
    // every light unblocked). The remembered ranges (triangle_range, unite_quarters) stay those of
    // unblocked lights, so callers use them only without states.
    void set_shadow_states(const ShadowState* states) { shadow_states_ = states; }

private:
    // Channel c over the points, for triangles of material `mat` whose lit components of light l are
    // some of any_mask(l) and all of all_mask(l) (one triangle: both its own mask).
    template <typename AnyMask, typename AllMask>
    ChannelInterval bound_points(int c, const Material& mat, const SurfacePoints& points, AnyMask&& any_mask,
                                 AllMask&& all_mask);
    void describe_hull(const SurfacePoints& points, HullGeometry& g);
    void block_powers(const Material& mat, int block, int from, int to, const std::uint8_t* any, int (*at)[4],
                      double* power);
    // bound_points for points on triangles[0, count), which share a material.
    ChannelInterval bound_triangles(int c, const std::int32_t* triangles, int count, const SurfacePoints& points);
    // Adds the points of `hull` on triangle t to `points`; false when they do not fit.
    static bool add_hull(const Triangle& tri, const PatchHull& hull, SurfacePoints& points);

    using LightRangesFn = void (*)(const CertifierLights&, const HullGeometry&, int, int, int, LightRanges&);
    using PowersFn = void (*)(const double*, const double*, int, double*);
    struct Slot {
        std::int64_t key = -1;
        ChannelInterval range;
    };
    static constexpr std::size_t slot_count = 4096;
    // Part 0: the whole triangle; 1 + k: its quarter k (k < 3 the corner quarter of corner k, 3 the
    // middle one). Its hull is built only when the range is not remembered.
    const ChannelInterval& remembered(int c, std::int32_t t, int part);

    const FrameContext& ctx_;
    const ShadowState* shadow_states_ = nullptr;
    CertifierLights lights_;
    LightRanges ranges_;
    LightRangesFn light_ranges_;
    PowersFn powers_;  // the bound's own x^y (double_power.inc), the same bits on every set
    std::vector<Slot> slots_;
    // light_share's, direct-mapped by triangle: every light's share at once (per-light mode only).
    static constexpr std::size_t share_slots = 64;
    std::vector<std::int32_t> share_triangle_;
    std::vector<double> shares_;
    SurfacePoints points_;                                 // scratch of bound and group_bound
    std::vector<Vec3d> view_ = std::vector<Vec3d>(SurfacePoints::capacity);  // scratch of bound_points
    std::vector<Vec3d> units_ = std::vector<Vec3d>(HullGeometry::paired);   // scratch of bound_points
};

// SPEC 13: the visibility of a channel's shadowed lights over the pieces of one segment or cell, for
// the certifier (Certifier::set_shadow_states): per light, lit or blocked where every piece proves
// it so, else unknown. Lights without shadow, or culled on a piece's triangle, count as lit there.
class ShadowProof {
public:
    explicit ShadowProof(const FrameContext& ctx);
    // Starts over for channel c's lights. In 1D, with the row and the pixels [first, last] the pieces
    // cover: a light proved lit or blocked over a range of the row that holds them is so here too
    // (fewer points), remembered from the last proof (subdivision tries a segment before its halves).
    void start(int c, int row = -1, int first = 0, int last = -1);
    // A piece: the points of triangle t in the hull of corners[0, count) (shadow_state), or with
    // count 0, points that could not be placed (every shadowed light unknown).
    // In 2D, `rows` (row_count pairs of points: each row's first and last pixel of the piece) are
    // tried one by one for a light the whole piece leaves unknown.
    void add_piece(std::int32_t t, const Vec3d* corners, int count, double slack, const Vec3d* rows = nullptr,
                   int row_count = 0);
    // In 1D: the piece of pixels [first, last] of `row` (`ids` the row's triangles), all on one
    // triangle. A light the triangle leaves unknown is read from its shadow along the triangle's
    // whole run on the row (segment_shadow, remembered: the row's segments share it), then where
    // that says unknown, proved over the piece itself.
    void add_row_piece(const std::int32_t* ids, int row, int first, int last);
    // The states, or null where every light is lit (the certificate as without shadows).
    const ShadowState* states();
    bool any_unknown() const { return unknown_; }
    // Forgets what was proved: a row starts afresh, so that its proofs never depend on which worker
    // shaded it before (in an earlier pass under a budget).
    void forget() {
        for (Proved& p : proved_) p.row = -1;
    }
    double seconds = 0;  // spent on proofs

private:
    struct Proved {
        int row = -1, first = 0, last = -1;
        ShadowState state = ShadowState::unknown;
    };
    const FrameContext& ctx_;
    int first_ = 0, last_ = 0;
    int row_ = -1, from_ = 0, to_ = -1;
    std::vector<ShadowState> state_;
    std::vector<std::uint8_t> seen_, known_;
    std::vector<Proved> proved_;  // per light, the last range of a row proved lit or blocked
    bool unknown_ = false;
    // Per triangle and light, this frame: 0 not yet tried, else 1 + the state over the whole
    // triangle (shadow_state of its three corners). Every shaded point of a triangle lies in it, so a
    // triangle proved lit or blocked is so for each of its pieces, at one query a triangle and light.
    std::vector<std::uint8_t> whole_triangle_;
    ShadowState whole_triangle(std::int32_t t, int light);
    // Whether a piece on triangle t still needs light l's state; the piece's state for it.
    bool needs(std::int32_t t, int l) const;
    void record(int l, ShadowState s);
    // A light's shadow along a triangle's run of pixels [first, last] on a row, remembered
    // (direct-mapped; a pure function of its key, so a miss only costs time), with the slack it was
    // found with.
    struct Window {
        std::int64_t row = -1;
        std::int32_t triangle = -1, light = -1, first = 0, last = -1;
        double slack = 0;
        SegmentShadow shadow;
    };
    std::vector<Window> windows_;
    BlockedSetMemo blocked_sets_;  // the windows' casters' blocked sets
    // Per (row, triangle), remembered the same way: its run of pixels on the row.
    struct Run {
        std::int64_t row = -1;
        std::int32_t triangle = -1, first = 0, last = -1;
    };
    std::vector<Run> runs_;
    const Window& window(std::int32_t t, int light, int row, int first, int last);
};

// The largest error channel c's interpolation may have over pixels on triangles[0, count): the
// threshold, or in per-light mode the least share of light c among them (Certifier::light_share;
// the lights' errors add up in the final colour).
double allowed_error(const FrameContext& ctx, Certifier& certifier, int c, const std::int32_t* triangles, int count);

}  // namespace adaptive
