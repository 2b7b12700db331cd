// A bounding volume hierarchy over triangles (binned SAH), for shadow rays (SPEC 13): any-hit
// segment and ray queries, and a conservative query of whether any triangle may meet a convex
// region (certification's "lit everywhere"). All arithmetic is scalar double with no reassociation,
// so an answer is the same on every instruction set and thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "util/vector_math.h"

namespace adaptive {

// A convex region as its vertices and the directions that may separate it from a box or a triangle
// (separating axis test): its face normals and its edge directions. A flat region (a triangle or
// quadrilateral) has its plane's normal as its one face.
struct ConvexRegion {
    static constexpr int max_vertices = 8, max_faces = 6, max_edges = 12;
    Vec3d vertex[max_vertices];
    Vec3d face[max_faces];
    Vec3d edge[max_edges];
    int vertices = 0, faces = 0, edges = 0;
    void add_vertex(const Vec3d& v) { vertex[vertices++] = v; }
    void add_face(const Vec3d& n) { face[faces++] = n; }
    void add_edge(const Vec3d& e) { edge[edges++] = e; }
};

class TriangleBvh {
public:
    // Over the triangles `indices` of `corners` (9 floats a triangle).
    TriangleBvh(const float* corners, const std::vector<std::int32_t>& indices);

    // The first triangle found, other than `skip`, that origin + t * direction meets for some t with
    // t_min < t < t_max (edges included), or -1.
    std::int32_t any_hit(const Vec3d& origin, const Vec3d& direction, double t_min, double t_max, std::int32_t skip) const;
    // Whether some triangle other than `skip` may meet the region grown by `pad`: false only where a
    // separating axis proves that none does.
    bool may_meet(const ConvexRegion& region, double pad, std::int32_t skip) const;
    // The triangles other than `skip` that may meet the region grown by `pad`, into `out`; false
    // (out incomplete) where there are more than `most`.
    // With `boxes_only`, the triangles whose boxes may meet it (more, found sooner: for a caller whose
    // own test of each is exact).
    bool collect(const ConvexRegion& region, double pad, std::int32_t skip, std::size_t most,
                 std::vector<std::int32_t>& out, bool boxes_only = false) const;

    std::size_t size() const { return index_.size(); }
    std::size_t node_count() const { return nodes_.size(); }

private:
    // Calls visit(t) for each triangle t other than `skip` that may meet the region, until it returns
    // false; whether it never did.
    template <typename Visit>
    bool for_each_meeting(const ConvexRegion& region, double pad, std::int32_t skip, bool boxes_only, Visit&& visit) const;

    struct Node {
        double lo[3], hi[3];
        std::int32_t first;  // leaf: its first triangle in index_; inner: its first child (the second follows it)
        std::int32_t count;  // triangles in the leaf; 0 for an inner node
    };
    std::vector<Node> nodes_;
    std::vector<std::int32_t> index_;  // the triangles in leaf order (their indices in the scene)
    std::vector<Vec3d> corner_;        // 3 a triangle, in leaf order
    std::vector<Vec3d> edge_;          // 2 a triangle: corner 1 - corner 0, corner 2 - corner 0
    // For region queries: the nodes with their boxes as centre and half extents, and each
    // triangle's box (in leaf order) the same way, 6 values a triangle.
    struct RegionNode {
        double box[6];
        std::int32_t first, count;  // as in Node
    };
    std::vector<RegionNode> region_nodes_;
    std::vector<double> triangle_box_;
    // For rays: each inner node as its two children's boxes side by side (structure of arrays), so
    // that one pair of SSE2 double operations tests both, with the scalar test's values.
    struct Pair {
        double lo[3][2], hi[3][2];
        std::int32_t first[2];  // leaf: its first triangle; inner: its pair
        std::int32_t count[2];  // triangles in the leaf; 0 for an inner child
    };
    std::vector<Pair> pairs_;
    // Whether leaf [first, first + count) has a hit; the triangle in `hit`.
    bool leaf_hit(std::int32_t first, std::int32_t count, const Vec3d& o, const Vec3d& d, double t_min, double t_max,
                  std::int32_t skip, std::int32_t& hit) const;
};

}  // namespace adaptive
