// Surface spans' smooth adjacency (SPEC 4, span = "surface"): corners welded by position, edges
// bucketed by their smaller welded end, and the rule for which neighbours a span continues into.
#include <algorithm>
#include <cstring>
#include <memory>
#include <type_traits>

#include "parallel.h"

#include "scene.h"

namespace adaptive {

namespace {

std::uint32_t bits_of(float v) {
    if (v == 0.f) v = 0.f;  // -0 and +0 are the same position
    std::uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

std::uint64_t mix(std::uint64_t h) {  // splitmix64's finaliser
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ull;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebull;
    return h ^ (h >> 31);
}

bool same_position(const Vec3& a, const Vec3& b) {
    return bits_of(a.x) == bits_of(b.x) && bits_of(a.y) == bits_of(b.y) && bits_of(a.z) == bits_of(b.z);
}

// Brings equal 64-bit hashes together (and sorts by them): two counting passes on the top 22 bits,
// then the short runs that share those bits sorted by the whole hash. Linear time for uniform hashes,
// with a fraction of a full radix sort's memory traffic. Each pass counts and scatters in `threads`
// consecutive parts, part p's items placed after part p - 1's in every bucket: the order of one
// thread, stable, whatever the thread count.
template <typename T, typename Hash>
void group_by_hash(std::vector<T>& items, Hash hash, int threads) {
    static_assert(std::is_trivially_copyable_v<T>, "items are moved as bytes");
    constexpr int digit_bits = 11, buckets = 1 << digit_bits;
    const std::size_t n = items.size();
    const int parts = n < (std::size_t(1) << 16) ? 1 : std::max(1, threads);
    std::unique_ptr<T[]> scratch(new T[n]);  // default-initialised: no pass over it before the scatter
    T* from = items.data();
    T* to = scratch.get();
    std::vector<std::size_t> count(std::size_t(parts) * buckets);
    const auto part_range = [&](int p, std::size_t& begin, std::size_t& end) {
        begin = n * std::size_t(p) / std::size_t(parts), end = n * std::size_t(p + 1) / std::size_t(parts);
    };
    for (int shift = 64 - 2 * digit_bits; shift < 64; shift += digit_bits) {
        std::fill(count.begin(), count.end(), 0);
        parallel_for(parts, parts, [&](int p, int) {
            std::size_t begin, end;
            part_range(p, begin, end);
            std::size_t* mine = count.data() + std::size_t(p) * buckets;
            for (std::size_t i = begin; i < end; ++i) ++mine[(hash(from[i]) >> shift) & (buckets - 1)];
        });
        std::size_t sum = 0;
        for (int d = 0; d < buckets; ++d)
            for (int p = 0; p < parts; ++p) {
                std::size_t& c = count[std::size_t(p) * buckets + std::size_t(d)];
                const std::size_t here = c;
                c = sum;
                sum += here;
            }
        parallel_for(parts, parts, [&](int p, int) {
            std::size_t begin, end;
            part_range(p, begin, end);
            std::size_t* mine = count.data() + std::size_t(p) * buckets;
            for (std::size_t i = begin; i < end; ++i) to[mine[(hash(from[i]) >> shift) & (buckets - 1)]++] = from[i];
        });
        std::swap(from, to);
    }
    // An even number of passes: the result is back in `items`.
    constexpr int prefix_shift = 64 - 2 * digit_bits;
    for (std::size_t i = 0; i < items.size();) {
        std::size_t j = i + 1;
        while (j < items.size() && (hash(items[j]) >> prefix_shift) == (hash(items[i]) >> prefix_shift)) ++j;
        // Stable: equal hashes keep their scatter order with any C++ standard library. The runs are
        // short (a few corners of one vertex, and rare prefix collisions): insertion sort, which
        // allocates nothing, unless one is long.
        if (j - i > 32) {
            std::stable_sort(items.begin() + std::ptrdiff_t(i), items.begin() + std::ptrdiff_t(j),
                             [&](const T& a, const T& b) { return hash(a) < hash(b); });
        } else {
            for (std::size_t k = i + 1; k < j; ++k) {
                const T item = items[k];
                std::size_t at = k;
                for (; at > i && hash(items[at - 1]) > hash(item); --at) items[at] = items[at - 1];
                items[at] = item;
            }
        }
        i = j;
    }
}

struct CornerEntry {
    std::uint64_t hash;
    std::uint32_t bits[3];  // the position, -0 folded into +0
    std::uint32_t corner;   // 3 * triangle + k
};

// An edge in the bucket of its smaller vertex: the larger vertex, and which edge it is.
struct EdgeEnd {
    std::uint32_t other;  // the larger vertex id (the same as the bucket's for a degenerate edge)
    std::int32_t code;    // triangle << 2 | edge, edge e running from corner e to corner e + 1
};

// Welds the corners into vertices: equal positions get one id, from 0 to vertex_count - 1.
std::vector<std::uint32_t> weld_corners(const Scene& scene, int threads, std::uint32_t& vertex_count) {
    const std::size_t corners = 3 * scene.triangles.size();
    std::vector<CornerEntry> entries(corners);
    for (std::size_t c = 0; c < corners; ++c) {
        const Vec3& p = scene.triangles[c / 3].corner[c % 3];
        CornerEntry& e = entries[c];
        e.bits[0] = bits_of(p.x), e.bits[1] = bits_of(p.y), e.bits[2] = bits_of(p.z);
        e.hash = mix((std::uint64_t(e.bits[0]) << 32 | e.bits[1]) ^ mix(e.bits[2] + 0x9e3779b97f4a7c15ull));
        e.corner = std::uint32_t(c);
    }
    group_by_hash(entries, [](const CornerEntry& e) { return e.hash; }, threads);
    std::vector<std::uint32_t> vertex(corners);
    std::uint32_t next = 0;
    for (std::size_t i = 0; i < corners;) {
        std::size_t j = i + 1;
        while (j < corners && entries[j].hash == entries[i].hash) ++j;
        // A hash shared by different positions (rare) gets one id per distinct position.
        for (std::size_t a = i; a < j; ++a) {
            std::size_t first = a;
            for (std::size_t b = i; b < a; ++b)
                if (std::memcmp(entries[b].bits, entries[a].bits, sizeof entries[a].bits) == 0) {
                    first = b;
                    break;
                }
            vertex[entries[a].corner] = first == a ? next++ : vertex[entries[first].corner];
        }
        i = j;
    }
    vertex_count = next;
    return vertex;
}

bool same_normal(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Joins the triangles of edge codes a and b (which share both corners) when the edge is smooth.
void join_if_smooth(const Scene& scene, std::vector<SmoothNeighbours>& neighbours, std::int32_t first, std::int32_t second) {
    const std::int32_t ta = first >> 2, tb = second >> 2;
    const int ea = first & 3, eb = second & 3;
    if (ta == tb) return;
    const Triangle& A = scene.triangles[std::size_t(ta)];
    const Triangle& B = scene.triangles[std::size_t(tb)];
    if (A.object != B.object || A.material != B.material || !A.projectable || !B.projectable) return;
    // Corners of the shared edge in each triangle, matched by position.
    const int a0 = ea, a1 = (ea + 1) % 3;
    int b0 = eb, b1 = (eb + 1) % 3;
    const bool opposite_winding = same_position(A.corner[a0], B.corner[b1]);
    if (opposite_winding) std::swap(b0, b1);
    if (!same_normal(A.normal[a0], B.normal[b0]) || !same_normal(A.normal[a1], B.normal[b1])) return;
    // Consistently wound neighbours keep their screen orientation unless the edge is a
    // silhouette (one faces the eye, the other away); for inconsistent winding the reverse.
    const bool same_orientation = A.clockwise_on_screen == B.clockwise_on_screen;
    if (same_orientation != opposite_winding) return;
    neighbours[std::size_t(ta)][ea] = tb;
    neighbours[std::size_t(tb)][eb] = ta;
}

}  // namespace

bool Scene::share_smooth_corner(std::int32_t a, std::int32_t b) const {
    const Triangle& A = triangles[std::size_t(a)];
    const Triangle& B = triangles[std::size_t(b)];
    if (A.object != B.object || A.material != B.material || !A.projectable || !B.projectable) return false;
    // Only triangles that touch at exactly one corner join here: two shared corners are a shared
    // edge, which joins only when smooth at both ends (smooth_neighbours), never through its one
    // smooth end.
    int shared = 0, corner_a = 0, corner_b = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (same_position(A.corner[i], B.corner[j])) ++shared, corner_a = i, corner_b = j;
    if (shared != 1) return false;
    // And no crease ends at the corner: neither triangle's edges through it (edge e runs from
    // corner e to e + 1) is a crease, so a row passing next to the corner crosses none.
    const auto& na = smooth_neighbours[std::size_t(a)];
    const auto& nb = smooth_neighbours[std::size_t(b)];
    for (std::int32_t edge : {na[corner_a], na[(corner_a + 2) % 3], nb[corner_b], nb[(corner_b + 2) % 3]})
        if (edge == crease_edge) return false;
    const Vec3& p = A.corner[corner_a];
    const Vec3& n = A.normal[corner_a];
    if (!same_normal(n, B.normal[corner_b])) return false;
    // No silhouette through the corner: with their faces turned to the side of the shared
    // normal, both face the eye or both face away.
    const Vec3 view = camera.orthographic ? camera.view_axis : camera.eye - p;
    const Vec3 fa = dot(A.face_normal, n) < 0.f ? -A.face_normal : A.face_normal;
    const Vec3 fb = dot(B.face_normal, n) < 0.f ? -B.face_normal : B.face_normal;
    return (dot(fa, view) > 0.f) == (dot(fb, view) > 0.f);
}

SurfaceTopology build_surface_topology(const Scene& scene, int threads) {
    const std::size_t n = scene.triangles.size();
    SurfaceTopology topology;
    topology.partner.assign(3 * n, SurfaceTopology::unshared);
    if (n == 0) return topology;
    std::uint32_t vertex_count = 0;
    const std::vector<std::uint32_t> vertex = weld_corners(scene, threads, vertex_count);
    // Edges bucketed by their smaller vertex (a counting sort): two edges are the same edge when
    // they sit in one bucket with the same larger vertex.
    const auto ends_of = [&](std::size_t edge, std::uint32_t& low, std::uint32_t& high) {
        const std::size_t t = edge / 3, e = edge % 3;
        const std::uint32_t a = vertex[3 * t + e], b = vertex[3 * t + (e + 1) % 3];
        low = std::min(a, b), high = std::max(a, b);
    };
    // In parts of consecutive edges, one a thread: each part counts its edges per bucket, and fills
    // its share of each bucket after the earlier parts' share, so the buckets hold their edges in
    // edge order whatever the thread count.
    const std::size_t edges = 3 * n;
    const int parts = std::max(1, std::min(threads, int(edges / 65536) + 1));
    const auto part_begin = [&](int part) { return edges * std::size_t(part) / std::size_t(parts); };
    std::vector<std::vector<std::uint32_t>> cursor(std::size_t(parts), std::vector<std::uint32_t>(vertex_count, 0));
    parallel_for(parts, parts, [&](int part, int) {
        std::uint32_t* count = cursor[std::size_t(part)].data();
        for (std::size_t edge = part_begin(part); edge < part_begin(part + 1); ++edge) {
            std::uint32_t low, high;
            ends_of(edge, low, high);
            ++count[low];
        }
    });
    std::vector<std::uint32_t> start(std::size_t(vertex_count) + 1, 0);
    std::uint32_t running = 0;
    for (std::size_t v = 0; v < vertex_count; ++v) {
        start[v] = running;
        for (int part = 0; part < parts; ++part) {
            const std::uint32_t count = cursor[std::size_t(part)][v];
            cursor[std::size_t(part)][v] = running;
            running += count;
        }
    }
    start[vertex_count] = running;
    std::vector<EdgeEnd> ends(edges);
    parallel_for(parts, parts, [&](int part, int) {
        std::uint32_t* fill = cursor[std::size_t(part)].data();
        for (std::size_t edge = part_begin(part); edge < part_begin(part + 1); ++edge) {
            std::uint32_t low, high;
            ends_of(edge, low, high);
            ends[fill[low]++] = {high, std::int32_t((edge / 3) << 2 | (edge % 3))};
        }
    });
    // An edge two triangles share, and no third: exactly two entries with its ends. Entry a of
    // entries [lo, hi), all of one bucket and the same larger vertex or searched for it.
    const auto settle = [&](const EdgeEnd* entries, std::size_t lo, std::size_t hi, std::size_t a, std::size_t v) {
        std::size_t same = 0, other = a;
        for (std::size_t b = lo; b < hi; ++b)
            if (b != a && entries[b].other == entries[a].other) ++same, other = b;
        const bool degenerate = entries[a].other == std::uint32_t(v);
        const std::int32_t code = entries[a].code;
        if (same > 0)
            topology.partner[3 * std::size_t(code >> 2) + (code & 3)] =
                same == 1 && !degenerate ? entries[other].code : SurfaceTopology::shared_by_many;
    };
    // A bucket is a vertex's few edges, searched pairwise; a long one (a fan around one vertex) is
    // sorted, and then each run of one larger vertex is searched. Each edge lies in one bucket, so
    // buckets settle on any thread.
    std::vector<std::vector<EdgeEnd>> sorted(std::size_t(std::max(1, threads)));
    parallel_for_chunks(vertex_count, threads, [&](int, std::size_t begin, std::size_t end, int worker) {
        std::vector<EdgeEnd>& scratch = sorted[std::size_t(worker)];
        for (std::size_t v = begin; v < end; ++v) {
            const EdgeEnd* bucket = ends.data() + start[v];
            const std::size_t count = start[v + 1] - start[v];
            if (count <= 32) {
                for (std::size_t a = 0; a < count; ++a) settle(bucket, 0, count, a, v);
                continue;
            }
            scratch.assign(bucket, bucket + count);
            std::sort(scratch.begin(), scratch.end(), [](const EdgeEnd& x, const EdgeEnd& y) {
                return x.other < y.other || (x.other == y.other && x.code < y.code);
            });
            for (std::size_t i = 0; i < count;) {
                std::size_t j = i + 1;
                while (j < count && scratch[j].other == scratch[i].other) ++j;
                for (std::size_t a = i; a < j; ++a) settle(scratch.data(), i, j, a, v);
                i = j;
            }
        }
    });
    return topology;
}

std::vector<SmoothNeighbours> build_smooth_adjacency(const Scene& scene, const SurfaceTopology& topology) {
    const std::size_t n = scene.triangles.size();
    std::vector<SmoothNeighbours> neighbours(n, {Scene::open_edge, Scene::open_edge, Scene::open_edge});
    // A shared edge is a crease until join_if_smooth says otherwise. In triangle order, so that
    // neighbours (usually close in memory) are read together.
    for (std::size_t t = 0; t < n; ++t)
        for (int e = 0; e < 3; ++e)
            if (topology.partner[3 * t + std::size_t(e)] != SurfaceTopology::unshared)
                neighbours[t][std::size_t(e)] = Scene::crease_edge;
    for (std::size_t t = 0; t < n; ++t)
        for (int e = 0; e < 3; ++e) {
            const std::int32_t other = topology.partner[3 * t + std::size_t(e)];
            if (other >= 0 && std::size_t(other >> 2) > t)
                join_if_smooth(scene, neighbours, std::int32_t(t << 2 | std::size_t(e)), other);
        }
    return neighbours;
}

}  // namespace adaptive
