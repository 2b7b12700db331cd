#include "bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <emmintrin.h>

namespace adaptive {

namespace {

constexpr int bins = 16;
constexpr int leaf_size = 4;
constexpr int balanced_from = 48;  // the depth from which nodes split at the median

constexpr double inf = std::numeric_limits<double>::infinity();

struct Bounds {
    double lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};
    void grow(const Vec3d& p) {
        const double v[3] = {p.x, p.y, p.z};
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], v[a]), hi[a] = std::max(hi[a], v[a]);
    }
    void grow(const Bounds& b) {
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], b.lo[a]), hi[a] = std::max(hi[a], b.hi[a]);
    }
    double area() const {
        const double x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
        return x < 0 ? 0.0 : 2.0 * (x * y + y * z + z * x);
    }
};

double coordinate(const Vec3d& v, int axis) { return axis == 0 ? v.x : axis == 1 ? v.y : v.z; }

// The projection of the region on `axis`.
void project(const ConvexRegion& r, const Vec3d& axis, double& lo, double& hi) {
    lo = inf, hi = -inf;
    for (int k = 0; k < r.vertices; ++k) {
        const double p = dot(r.vertex[k], axis);
        lo = std::min(lo, p), hi = std::max(hi, p);
    }
}

// Whether the intervals [a_lo, a_hi] and [b_lo, b_hi] are apart by more than the pad along an axis of
// length `norm`.
bool apart(double a_lo, double a_hi, double b_lo, double b_hi, double pad, double norm) {
    const double gap = pad * norm;
    return a_hi + gap < b_lo || b_hi + gap < a_lo;
}

// The axes that may separate the region from any box (the box's faces, the region's faces, and
// each region edge crossed with each box axis), with the region's projection on each: fixed for a
// query, so each node costs one projection of its box per axis.
struct BoxAxes {
    // Padded to whole pairs (an axis of 0 that separates nothing), as structure of arrays: two axes
    // a step in SSE2, each lane the scalar test's operations.
    static constexpr int capacity = 3 + ConvexRegion::max_faces + 3 * ConvexRegion::max_edges + 1;
    double x[capacity], y[capacity], z[capacity];            // the axis
    double abs_x[capacity], abs_y[capacity], abs_z[capacity];  // its components' magnitudes
    double lo[capacity], hi_gap[capacity], gap[capacity];    // the region's projection; hi + gap
    int count = 0;

    BoxAxes(const ConvexRegion& r, double pad) {
        // The region's faces first: a thin region (a row's fan towards the light) is apart from most
        // boxes along its own normal.
        const Vec3d units[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        for (int f = 0; f < r.faces; ++f) add(r, r.face[f], pad);
        for (const Vec3d& u : units) add(r, u, pad);
        for (int e = 0; e < r.edges; ++e)
            for (const Vec3d& u : units) add(r, cross(r.edge[e], u), pad);
        if (count % 2 != 0) {
            x[count] = y[count] = z[count] = abs_x[count] = abs_y[count] = abs_z[count] = gap[count] = 0.0;
            lo[count] = -inf, hi_gap[count] = inf;
            ++count;
        }
    }
    void add(const ConvexRegion& r, const Vec3d& a, double pad) {
        const double norm = length(a);
        if (!(norm > 0.0)) return;
        x[count] = a.x, y[count] = a.y, z[count] = a.z;
        abs_x[count] = std::fabs(a.x), abs_y[count] = std::fabs(a.y), abs_z[count] = std::fabs(a.z);
        gap[count] = pad * norm;
        double hi;
        project(r, a, lo[count], hi);
        hi_gap[count] = hi + gap[count];
        ++count;
    }
    // Whether some axis separates the box, given as its centre and half extents (centred_box): the
    // projections c.a +- h.|a| against the region's, apart by more than the gap.
    bool separated(const double* box) const {
        const __m128d cx = _mm_set1_pd(box[0]), cy = _mm_set1_pd(box[1]), cz = _mm_set1_pd(box[2]);
        const __m128d hx = _mm_set1_pd(box[3]), hy = _mm_set1_pd(box[4]), hz = _mm_set1_pd(box[5]);
        for (int k = 0; k < count; k += 2) {
            const __m128d centre = _mm_add_pd(_mm_add_pd(_mm_mul_pd(cx, _mm_loadu_pd(x + k)), _mm_mul_pd(cy, _mm_loadu_pd(y + k))),
                                              _mm_mul_pd(cz, _mm_loadu_pd(z + k)));
            const __m128d radius = _mm_add_pd(_mm_add_pd(_mm_mul_pd(hx, _mm_loadu_pd(abs_x + k)), _mm_mul_pd(hy, _mm_loadu_pd(abs_y + k))),
                                              _mm_mul_pd(hz, _mm_loadu_pd(abs_z + k)));
            const __m128d below = _mm_cmplt_pd(_mm_loadu_pd(hi_gap + k), _mm_sub_pd(centre, radius));
            const __m128d above = _mm_cmplt_pd(_mm_add_pd(_mm_add_pd(centre, radius), _mm_loadu_pd(gap + k)), _mm_loadu_pd(lo + k));
            if (_mm_movemask_pd(_mm_or_pd(below, above)) != 0) return true;
        }
        return false;
    }
};

// The box's centre and half extents into out[0, 6): what each separating axis test of it reads.
void centred_box(const double lo[3], const double hi[3], double* out) {
    for (int a = 0; a < 3; ++a) out[a] = (lo[a] + hi[a]) * 0.5, out[3 + a] = (hi[a] - lo[a]) * 0.5;
}

// Separating axis test of the region against triangle (a, b, c).
bool separated_from_triangle(const ConvexRegion& r, const Vec3d& a, const Vec3d& b, const Vec3d& c, double pad) {
    const auto triangle_apart = [&](const Vec3d& axis) {
        const double norm = length(axis);
        if (!(norm > 0.0)) return false;
        double r_lo, r_hi;
        project(r, axis, r_lo, r_hi);
        const double pa = dot(a, axis), pb = dot(b, axis), pc = dot(c, axis);
        return apart(r_lo, r_hi, std::min({pa, pb, pc}), std::max({pa, pb, pc}), pad, norm);
    };
    const Vec3d edges[3] = {b - a, c - b, a - c};
    const Vec3d normal = cross(edges[0], edges[1]);
    if (triangle_apart(normal)) return true;
    for (int f = 0; f < r.faces; ++f)
        if (triangle_apart(r.face[f])) return true;
    for (int e = 0; e < r.edges; ++e)
        for (const Vec3d& t : edges)
            if (triangle_apart(cross(r.edge[e], t))) return true;
    for (const Vec3d& t : edges)  // in the triangle's plane: where the region is flat in it too
        if (triangle_apart(cross(normal, t))) return true;
    return false;
}

// Binned SAH on one axis: the cheapest of its bins - 1 planes through the centres' bounds of
// order[begin, end), where cheaper than best_cost (which it then updates, with axis and bin).
void cheaper_split_on(int axis, const std::vector<Bounds>& boxes, const std::vector<Vec3d>& centre,
                      const std::vector<std::int32_t>& order, std::int32_t begin, std::int32_t end, const Bounds& box,
                      const Bounds& centres, double& best_cost, int& best_axis, int& best_split) {
    const double lo = centres.lo[axis], extent = centres.hi[axis] - lo;
    if (!(extent > 0.0)) return;
    Bounds bin_box[bins];
    int bin_count[bins] = {};
    for (std::int32_t i = begin; i < end; ++i) {
        const std::size_t t = std::size_t(order[std::size_t(i)]);
        const int b = std::min(bins - 1, int((coordinate(centre[t], axis) - lo) / extent * bins));
        ++bin_count[b], bin_box[b].grow(boxes[t]);
    }
    double right_area[bins];
    int right_count[bins];
    Bounds right;
    int rc = 0;
    for (int b = bins - 1; b > 0; --b) {
        right.grow(bin_box[b]), rc += bin_count[b];
        right_area[b] = right.area(), right_count[b] = rc;
    }
    Bounds left;
    int lc = 0;
    for (int b = 0; b < bins - 1; ++b) {
        left.grow(bin_box[b]), lc += bin_count[b];
        if (lc == 0 || right_count[b + 1] == 0) continue;
        const double cost = box.area() * 0.125 + lc * left.area() + right_count[b + 1] * right_area[b + 1];
        if (cost < best_cost) best_cost = cost, best_axis = axis, best_split = b;
    }
}

// Halves order[begin, end) by the median centre on the centres' widest axis; returns the middle.
std::int32_t median_split(const std::vector<Vec3d>& centre, const Bounds& centres, std::vector<std::int32_t>& order,
                          std::int32_t begin, std::int32_t end) {
    int axis = 0;
    for (int a = 1; a < 3; ++a)
        if (centres.hi[a] - centres.lo[a] > centres.hi[axis] - centres.lo[axis]) axis = a;
    const std::int32_t split = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + split, order.begin() + end,
                     [&](std::int32_t a, std::int32_t b) {
                         const double ca = coordinate(centre[std::size_t(a)], axis), cb = coordinate(centre[std::size_t(b)], axis);
                         return ca < cb || (ca == cb && a < b);
                     });
    return split;
}

}  // namespace

TriangleBvh::TriangleBvh(const float* corners, const std::vector<std::int32_t>& indices) {
    const std::size_t n = indices.size();
    std::vector<Bounds> boxes(n);
    std::vector<Vec3d> centre(n);
    for (std::size_t i = 0; i < n; ++i) {
        const float* p = corners + 9 * std::size_t(indices[i]);
        for (int k = 0; k < 3; ++k) boxes[i].grow(Vec3d{p[3 * k], p[3 * k + 1], p[3 * k + 2]});
        centre[i] = Vec3d{(boxes[i].lo[0] + boxes[i].hi[0]) * 0.5, (boxes[i].lo[1] + boxes[i].hi[1]) * 0.5,
                          (boxes[i].lo[2] + boxes[i].hi[2]) * 0.5};
    }
    std::vector<std::int32_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = std::int32_t(i);
    if (n == 0) return;
    nodes_.reserve(2 * n);
    struct Task {
        std::int32_t node, begin, end, depth;
    };
    std::vector<Task> tasks;
    nodes_.push_back(Node{});
    tasks.push_back({0, 0, std::int32_t(n), 0});
    while (!tasks.empty()) {
        const Task task = tasks.back();
        tasks.pop_back();
        Bounds box, centres;
        for (std::int32_t i = task.begin; i < task.end; ++i) box.grow(boxes[std::size_t(order[std::size_t(i)])]), centres.grow(centre[std::size_t(order[std::size_t(i)])]);
        Node& node = nodes_[std::size_t(task.node)];  // (until nodes_ grows below)
        // Widened by a relative step, so that rounding in a ray's slab test never drops a hit the
        // triangle test (exact to double rounding) would make.
        for (int a = 0; a < 3; ++a) {
            const double slack = 1e-9 * (std::fabs(box.lo[a]) + std::fabs(box.hi[a])) + 1e-300;
            node.lo[a] = box.lo[a] - slack, node.hi[a] = box.hi[a] + slack;
        }
        const std::int32_t count = task.end - task.begin;
        // Binned SAH: the cheapest split among bins - 1 planes on each axis of the centres' bounds.
        int best_axis = -1, best_split = 0;
        double best_cost = double(count) * box.area();
        if (count > leaf_size)
            for (int axis = 0; axis < 3; ++axis)
                cheaper_split_on(axis, boxes, centre, order, task.begin, task.end, box, centres, best_cost, best_axis, best_split);
        std::int32_t split = 0;
        if (task.depth >= balanced_from && count > leaf_size) {
            // Deep in a lopsided tree: halves by the median centre on the widest axis, which bounds the
            // depth (and the traversal's stack).
            split = median_split(centre, centres, order, task.begin, task.end);
        } else if (best_axis < 0) {
            node.first = task.begin, node.count = count;
            continue;
        } else {
            const double lo = centres.lo[best_axis], extent = centres.hi[best_axis] - lo;
            const auto middle = std::stable_partition(order.begin() + task.begin, order.begin() + task.end, [&](std::int32_t t) {
                return std::min(bins - 1, int((coordinate(centre[std::size_t(t)], best_axis) - lo) / extent * bins)) <= best_split;
            });
            split = std::int32_t(middle - order.begin());
        }
        const std::int32_t left_node = std::int32_t(nodes_.size());
        nodes_.push_back(Node{});
        const std::int32_t right_node = std::int32_t(nodes_.size());
        nodes_.push_back(Node{});
        nodes_[std::size_t(task.node)].first = left_node, nodes_[std::size_t(task.node)].count = 0;
        tasks.push_back({right_node, split, task.end, task.depth + 1});
        tasks.push_back({left_node, task.begin, split, task.depth + 1});
    }
    index_.resize(n), corner_.resize(3 * n), edge_.resize(2 * n), triangle_box_.resize(6 * n);
    for (std::size_t i = 0; i < n; ++i) {
        const std::int32_t t = indices[std::size_t(order[i])];
        index_[i] = t;
        const float* p = corners + 9 * std::size_t(t);
        for (int k = 0; k < 3; ++k) corner_[3 * i + std::size_t(k)] = Vec3d{p[3 * k], p[3 * k + 1], p[3 * k + 2]};
        edge_[2 * i] = corner_[3 * i + 1] - corner_[3 * i], edge_[2 * i + 1] = corner_[3 * i + 2] - corner_[3 * i];
        const Bounds& box = boxes[std::size_t(order[i])];
        centred_box(box.lo, box.hi, &triangle_box_[6 * i]);
    }
    region_nodes_.resize(nodes_.size());
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
        centred_box(nodes_[k].lo, nodes_[k].hi, region_nodes_[k].box);
        region_nodes_[k].first = nodes_[k].first, region_nodes_[k].count = nodes_[k].count;
    }
    // The pairs: inner node k's (in the nodes' order) at pair_of[k].
    std::vector<std::int32_t> pair_of(nodes_.size(), -1);
    for (std::size_t k = 0; k < nodes_.size(); ++k)
        if (nodes_[k].count == 0) pair_of[k] = std::int32_t(pairs_.size()), pairs_.push_back(Pair{});
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
        if (nodes_[k].count != 0) continue;
        Pair& pair = pairs_[std::size_t(pair_of[k])];
        for (int c = 0; c < 2; ++c) {
            const Node& child = nodes_[std::size_t(nodes_[k].first + c)];
            for (int a = 0; a < 3; ++a) pair.lo[a][c] = child.lo[a], pair.hi[a][c] = child.hi[a];
            pair.count[c] = child.count;
            pair.first[c] = child.count == 0 ? pair_of[std::size_t(nodes_[k].first + c)] : child.first;
        }
    }
}

bool TriangleBvh::leaf_hit(std::int32_t first, std::int32_t count, const Vec3d& o, const Vec3d& d, double t_min,
                           double t_max, std::int32_t skip, std::int32_t& hit) const {
    for (std::int32_t i = first; i < first + count; ++i) {
        if (index_[std::size_t(i)] == skip) continue;
        // Moeller-Trumbore.
        const Vec3d& v0 = corner_[3 * std::size_t(i)];
        const Vec3d& e1 = edge_[2 * std::size_t(i)];
        const Vec3d& e2 = edge_[2 * std::size_t(i) + 1];
        const Vec3d p = cross(d, e2);
        const double det = dot(e1, p);
        if (det == 0.0) continue;
        const double inv_det = 1.0 / det;
        const Vec3d s = o - v0;
        const double u = dot(s, p) * inv_det;
        if (!(u >= 0.0 && u <= 1.0)) continue;
        const Vec3d q = cross(s, e1);
        const double v = dot(d, q) * inv_det;
        if (!(v >= 0.0 && u + v <= 1.0)) continue;
        const double t = dot(e2, q) * inv_det;
        if (t > t_min && t < t_max) {
            hit = index_[std::size_t(i)];
            return true;
        }
    }
    return false;
}

std::int32_t TriangleBvh::any_hit(const Vec3d& o, const Vec3d& d, double t_min, double t_max, std::int32_t skip) const {
    if (nodes_.empty()) return -1;
    const double orig[3] = {o.x, o.y, o.z}, dir[3] = {d.x, d.y, d.z};
    // Per axis: the slab's near and far planes' distances (t = (plane - origin) / direction, widened
    // by a relative step), or on an axis the ray runs along, whether its origin lies between them.
    double inv[3];
    bool along[3], towards_lo[3];
    for (int a = 0; a < 3; ++a) inv[a] = 1.0 / dir[a], along[a] = dir[a] == 0.0, towards_lo[a] = !(inv[a] >= 0.0);
    const auto enters = [&](const double lo[3], const double hi[3]) {
        double enter = t_min, leave = t_max;
        for (int a = 0; a < 3; ++a) {
            if (along[a]) {
                if (orig[a] < lo[a] || orig[a] > hi[a]) return false;
                continue;
            }
            const double t0 = ((towards_lo[a] ? hi[a] : lo[a]) - orig[a]) * inv[a];
            const double t1 = ((towards_lo[a] ? lo[a] : hi[a]) - orig[a]) * inv[a];
            enter = std::max(enter, t0 - 1e-12 * std::fabs(t0)), leave = std::min(leave, t1 + 1e-12 * std::fabs(t1));
        }
        return enter <= leave;
    };
    std::int32_t hit = -1;
    const Node& root = nodes_[0];
    if (!enters(root.lo, root.hi)) return -1;
    if (root.count != 0) return leaf_hit(root.first, root.count, o, d, t_min, t_max, skip, hit) ? hit : -1;
    // Both children of a pair at once: the same operations as `enters`, two lanes wide.
    const __m128d sign = _mm_set1_pd(-0.0), relative = _mm_set1_pd(1e-12);
    __m128d origin[3], inverse[3];
    for (int a = 0; a < 3; ++a) origin[a] = _mm_set1_pd(orig[a]), inverse[a] = _mm_set1_pd(inv[a]);
    const __m128d enter0 = _mm_set1_pd(t_min), leave0 = _mm_set1_pd(t_max);
    // Depth first, the first child first: the order of the nodes' own traversal. An entry: a pair
    // (count 0) or a leaf's triangles.
    struct Entry {
        std::int32_t first, count;
    };
    Entry stack[128];
    int top = 0;
    stack[top++] = {0, 0};
    while (top > 0) {
        const Entry entry = stack[--top];
        if (entry.count != 0) {
            if (leaf_hit(entry.first, entry.count, o, d, t_min, t_max, skip, hit)) return hit;
            continue;
        }
        const Pair& pair = pairs_[std::size_t(entry.first)];
        __m128d enter = enter0, leave = leave0, outside = _mm_setzero_pd();
        for (int a = 0; a < 3; ++a) {
            const __m128d lo = _mm_loadu_pd(pair.lo[a]), hi = _mm_loadu_pd(pair.hi[a]);
            if (along[a]) {
                outside = _mm_or_pd(outside, _mm_or_pd(_mm_cmplt_pd(origin[a], lo), _mm_cmpgt_pd(origin[a], hi)));
                continue;
            }
            const __m128d t0 = _mm_mul_pd(_mm_sub_pd(towards_lo[a] ? hi : lo, origin[a]), inverse[a]);
            const __m128d t1 = _mm_mul_pd(_mm_sub_pd(towards_lo[a] ? lo : hi, origin[a]), inverse[a]);
            // max(enter, x) and min(leave, x) as std::max and std::min take them (x NaN: enter, leave).
            enter = _mm_max_pd(_mm_sub_pd(t0, _mm_mul_pd(relative, _mm_andnot_pd(sign, t0))), enter);
            leave = _mm_min_pd(_mm_add_pd(t1, _mm_mul_pd(relative, _mm_andnot_pd(sign, t1))), leave);
        }
        const int entered = _mm_movemask_pd(_mm_andnot_pd(outside, _mm_cmple_pd(enter, leave)));
        if (entered & 2) stack[top++] = {pair.first[1], pair.count[1]};
        if (entered & 1) {
            if (pair.count[0] == 0) stack[top++] = {pair.first[0], 0};
            else if (leaf_hit(pair.first[0], pair.count[0], o, d, t_min, t_max, skip, hit)) return hit;
        }
    }
    return -1;
}

template <typename Visit>
bool TriangleBvh::for_each_meeting(const ConvexRegion& region, double pad, std::int32_t skip, bool boxes_only,
                                   Visit&& visit) const {
    if (nodes_.empty()) return true;
    const BoxAxes axes(region, pad);
    std::int32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const RegionNode& n = region_nodes_[std::size_t(stack[--top])];
        if (axes.separated(n.box)) continue;
        if (n.count == 0) {
            stack[top++] = n.first + 1, stack[top++] = n.first;
            continue;
        }
        for (std::int32_t i = n.first; i < n.first + n.count; ++i) {
            if (index_[std::size_t(i)] == skip) continue;
            const Vec3d* c = &corner_[3 * std::size_t(i)];
            // The triangle's box first: most candidates of a leaf fail there.
            if (axes.separated(&triangle_box_[6 * std::size_t(i)]) ||
                (!boxes_only && separated_from_triangle(region, c[0], c[1], c[2], pad)))
                continue;
            if (!visit(index_[std::size_t(i)])) return false;
        }
    }
    return true;
}

bool TriangleBvh::may_meet(const ConvexRegion& region, double pad, std::int32_t skip) const {
    return !for_each_meeting(region, pad, skip, false, [](std::int32_t) { return false; });
}

bool TriangleBvh::collect(const ConvexRegion& region, double pad, std::int32_t skip, std::size_t most,
                          std::vector<std::int32_t>& out, bool boxes_only) const {
    out.clear();
    return for_each_meeting(region, pad, skip, boxes_only, [&](std::int32_t t) {
        if (out.size() == most) return false;
        out.push_back(t);
        return true;
    });
}

}  // namespace adaptive
