// Surface spans' smooth adjacency (SPEC 4, span = "surface"): corners welded by position, edges
// bucketed by their smaller welded end, and the rule for which neighbours a span continues into.
#include <algorithm>
#include <cstring>
#include <memory>

#include "util/buffer.h"
#include "util/parallel.h"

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

// A stable counting sort of items [0, n) into `buckets` buckets, in consecutive parts, one a
// thread: each part counts its items per bucket, then places its share of each bucket after the
// earlier parts' share, so every bucket holds its items in item order whatever the thread count.
// place(i, at) puts item i at position `at`. Returns where each bucket starts (buckets + 1 entries).
template <typename BucketOf, typename Place>
std::vector<std::uint32_t> scatter_by_bucket(std::size_t n, std::size_t buckets, int threads, BucketOf&& bucket_of,
                                             Place&& place) {
    const int parts = std::max(1, std::min(threads, int(n / 65536) + 1));
    const auto part_begin = [&](int part) { return n * std::size_t(part) / std::size_t(parts); };
    std::vector<std::uint32_t> cursor(std::size_t(parts) * buckets, 0);  // per part: counts, then next positions
    parallel_for(parts, parts, [&](int part, int) {
        std::uint32_t* count = cursor.data() + std::size_t(part) * buckets;
        for (std::size_t i = part_begin(part), end = part_begin(part + 1); i < end; ++i) ++count[bucket_of(i)];
    });
    std::vector<std::uint32_t> start = bucket_starts(cursor, std::size_t(parts), buckets);
    parallel_for(parts, parts, [&](int part, int) {
        std::uint32_t* fill = cursor.data() + std::size_t(part) * buckets;
        for (std::size_t i = part_begin(part), end = part_begin(part + 1); i < end; ++i) place(i, fill[bucket_of(i)]++);
    });
    return start;
}

// An edge in the bucket of its smaller vertex: the larger vertex, and which edge it is.
struct EdgeEnd {
    std::uint32_t other;  // the larger vertex id (the same as the bucket's for a degenerate edge)
    std::int32_t code;    // triangle << 2 | edge, edge e running from corner e to corner e + 1
};

// A corner's world-space position bits as given (3 words for float32, 6 for float64), -0 folded into
// +0, the low half of their hash (which picks its slot in its bucket's table), and the corner
// (3 * triangle + k): 20 bytes for float32.
template <int Words>
struct CornerEntry {
    std::uint32_t bits[Words];
    std::uint32_t corner;
    std::uint32_t hash;
};

std::uint64_t position_hash(const std::uint32_t (&bits)[3]) {
    return mix((std::uint64_t(bits[0]) << 32 | bits[1]) ^ mix(bits[2] + 0x9e3779b97f4a7c15ull));
}
std::uint64_t position_hash(const std::uint32_t (&bits)[6]) {
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (int i = 0; i < 6; i += 2) h = mix(h ^ (std::uint64_t(bits[i]) << 32 | bits[i + 1]));
    return h;
}

// Corner c's position bits: float32's as given, or float64's in two words a coordinate.
void position_bits(const float* world, std::size_t c, std::uint32_t (&bits)[3]) {
    for (int a = 0; a < 3; ++a) bits[a] = bits_of(world[3 * c + std::size_t(a)]);
}
void position_bits(const double* world, std::size_t c, std::uint32_t (&bits)[6]) {
    for (int a = 0; a < 3; ++a) {
        double v = world[3 * c + std::size_t(a)];
        if (v == 0.0) v = 0.0;  // -0 and +0 are the same position
        std::uint64_t b;
        std::memcpy(&b, &v, sizeof b);
        bits[2 * a] = std::uint32_t(b >> 32), bits[2 * a + 1] = std::uint32_t(b);
    }
}

// Welds the corners into vertices: equal positions get one id, from 0 to vertex_count - 1. The
// corners are scattered once into up to 2^11 buckets by their hash's top bits (stable, in corner
// order), so that each bucket, a thousand corners or a few, is welded in cache by a small hash
// table keyed on the exact position bits. Ids are numbered bucket by bucket, in first-seen order
// inside each: the same on any thread count. (The edges found from them do not depend on the
// numbering.)
template <typename Real, int Words>
Buffer<std::uint32_t> weld_corners(const Real* world, std::size_t triangles, MemoryPool* memory, int threads,
                                   std::uint32_t& vertex_count) {
    const std::size_t corners = 3 * triangles;
    // Up to 32k corners, one table (at most 64k slots, 256 KB: in a core's L2), so that the ids follow
    // the corners' order and the edges' settling below stays in cache (at 27k corners: welding as
    // fast, settling 0.28 -> 0.16 ms); at 110k corners buckets win again (1.9 against 2.5 ms to weld).
    int bucket_bits = 0;
    while (corners > 32768 && bucket_bits < 11 && (corners >> bucket_bits) > 1024) ++bucket_bits;
    const int buckets = 1 << bucket_bits;
    // Arrays below are written whole on the threads before they are read: not zero-filled first.
    // Each corner's hash is worked out once: its top bits pick the bucket, its low half the slot
    // there (a table has at most 2^32 slots: max_triangles).
    Buffer<std::uint32_t> hash_of(corners, memory);
    Buffer<std::uint16_t> bucket_of(corners, memory);
    parallel_for_chunks(corners, threads, [&](int, std::size_t begin, std::size_t end, int) {
        for (std::size_t c = begin; c < end; ++c) {
            std::uint32_t bits[Words];
            position_bits(world, c, bits);
            const std::uint64_t hash = position_hash(bits);
            hash_of[c] = std::uint32_t(hash);
            bucket_of[c] = bucket_bits > 0 ? std::uint16_t(hash >> (64 - bucket_bits)) : 0;
        }
    });
    Buffer<CornerEntry<Words>> entries(corners, memory);  // each one written below
    const std::vector<std::uint32_t> bucket_start = scatter_by_bucket(
        corners, buckets, threads, [&](std::size_t c) { return bucket_of[c]; },
        [&](std::size_t c, std::uint32_t at) {
            position_bits(world, c, entries[at].bits);
            entries[at].corner = std::uint32_t(c);
            entries[at].hash = hash_of[c];
        });
    // Per bucket, local ids; its vertex count, for the offsets added below.
    Buffer<std::uint32_t> vertex(corners, memory);
    std::vector<std::uint32_t> bucket_vertices(buckets + 1, 0);
    const int buckets_per_job = std::max(1, std::min(32, buckets / 8));
    std::vector<std::vector<std::int32_t>> tables(std::size_t(std::max(1, threads)));
    parallel_for(buckets / buckets_per_job, threads, [&](int job, int worker) {
        std::vector<std::int32_t>& table = tables[std::size_t(worker)];
        for (int b = job * buckets_per_job; b < (job + 1) * buckets_per_job; ++b) {
            const CornerEntry<Words>* bucket = entries.data() + bucket_start[std::size_t(b)];
            const std::size_t count = bucket_start[std::size_t(b) + 1] - bucket_start[std::size_t(b)];
            std::size_t slots = 16;
            while (slots < 2 * count) slots *= 2;
            table.assign(slots, -1);  // the entry that first showed a position
            std::uint32_t next = 0;
            for (std::size_t k = 0; k < count; ++k) {
                const CornerEntry<Words>& e = bucket[k];
                std::size_t slot = std::size_t(e.hash) & (slots - 1);
                while (table[slot] >= 0 && std::memcmp(bucket[table[slot]].bits, e.bits, sizeof e.bits) != 0)
                    slot = (slot + 1) & (slots - 1);
                if (table[slot] < 0) {
                    table[slot] = std::int32_t(k);
                    vertex[e.corner] = next++;
                } else {
                    vertex[e.corner] = vertex[bucket[table[slot]].corner];
                }
            }
            bucket_vertices[std::size_t(b) + 1] = next;
        }
    });
    for (int b = 0; b < buckets; ++b) bucket_vertices[std::size_t(b) + 1] += bucket_vertices[std::size_t(b)];
    vertex_count = bucket_vertices[buckets];
    parallel_for_chunks(corners, threads, [&](int, std::size_t begin, std::size_t end, int) {
        for (std::size_t c = begin; c < end; ++c) vertex[c] += bucket_vertices[bucket_of[c]];
    });
    return vertex;
}

bool same_normal(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Whether the edge of codes first and second (which share both corners; first's triangle the
// smaller) joins its two triangles: a smooth edge, no silhouette.
bool smooth_edge(const Scene& scene, std::int32_t first, std::int32_t second) {
    const std::int32_t ta = first >> 2, tb = second >> 2;
    const int ea = first & 3, eb = second & 3;
    const Triangle& A = scene.triangles[std::size_t(ta)];
    const Triangle& B = scene.triangles[std::size_t(tb)];
    if (A.object != B.object || A.material != B.material || !A.projectable || !B.projectable) return false;
    // Corners of the shared edge in each triangle, matched by position.
    const int a0 = ea, a1 = (ea + 1) % 3;
    int b0 = eb, b1 = (eb + 1) % 3;
    const bool opposite_winding = same_position(A.corner[a0], B.corner[b1]);
    if (opposite_winding) std::swap(b0, b1);
    if (!same_normal(A.normal[a0], B.normal[b0]) || !same_normal(A.normal[a1], B.normal[b1])) return false;
    // Consistently wound neighbours keep their screen orientation unless the edge is a
    // silhouette (one faces the eye, the other away); for inconsistent winding the reverse.
    const bool same_orientation = A.clockwise_on_screen == B.clockwise_on_screen;
    return same_orientation == opposite_winding;
}

}  // namespace

bool Scene::share_smooth_corner(std::int32_t a, std::int32_t b) const {
    if (smooth_neighbours.empty()) return false;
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

SurfaceTopology build_surface_topology(const SceneDesc& desc, MemoryPool* memory, int threads) {
    const std::size_t n = desc.triangle_count;
    SurfaceTopology topology;
    topology.partner = Buffer<std::int32_t>(3 * n, memory);  // every edge settles its own entry below
    if (n == 0) return topology;
    std::uint32_t vertex_count = 0;
    const Buffer<std::uint32_t> vertex =
        desc.triangles_double != nullptr ? weld_corners<double, 6>(desc.triangles_double, n, memory, threads, vertex_count)
                                         : weld_corners<float, 3>(desc.triangles, n, memory, threads, vertex_count);
    // Edges bucketed by their smaller vertex (scatter_by_bucket): two edges are the same edge when
    // they sit in one bucket with the same larger vertex.
    const auto ends_of = [&](std::size_t edge, std::uint32_t& low, std::uint32_t& high) {
        const std::size_t t = edge / 3, e = edge % 3;
        const std::uint32_t a = vertex[3 * t + e], b = vertex[3 * t + (e + 1) % 3];
        low = std::min(a, b), high = std::max(a, b);
    };
    const std::size_t edges = 3 * n;
    Buffer<EdgeEnd> ends(edges, memory);
    const std::vector<std::uint32_t> start = scatter_by_bucket(
        edges, vertex_count, threads,
        [&](std::size_t edge) {
            std::uint32_t low, high;
            ends_of(edge, low, high);
            return low;
        },
        [&](std::size_t edge, std::uint32_t at) {
            std::uint32_t low, high;
            ends_of(edge, low, high);
            ends[at] = {high, std::int32_t((edge / 3) << 2 | (edge % 3))};
        });
    // An edge two triangles share, and no third: exactly two entries with its ends. Entry a of
    // entries [lo, hi), all of one bucket and the same larger vertex or searched for it.
    const auto settle = [&](const EdgeEnd* entries, std::size_t lo, std::size_t hi, std::size_t a, std::size_t v) {
        // Branch-free: whether two ends match is a coin toss the predictor cannot learn.
        const std::uint32_t larger = entries[a].other;
        std::size_t same = 0, other = a;
        for (std::size_t b = lo; b < hi; ++b) {
            const bool match = entries[b].other == larger && b != a;
            same += match;
            other = match ? b : other;
        }
        const bool degenerate = larger == std::uint32_t(v);
        const std::int32_t code = entries[a].code;
        topology.partner[3 * std::size_t(code >> 2) + (code & 3)] =
            same == 0                    ? SurfaceTopology::unshared
            : same == 1 && !degenerate ? entries[other].code
                                       : SurfaceTopology::shared_by_many;
    };
    // A bucket is a vertex's few edges, searched pairwise; a long one (a fan around one vertex) is
    // sorted, and then each run of one larger vertex is searched. Each edge lies in one bucket, so
    // buckets settle on any thread.
    // The partners settled lie all over the array: threads would share its cache lines, so a small
    // mesh's few thousand buckets stay on one (measured slower on two).
    const int settle_threads = threads_for_light_pass(vertex_count, threads);
    std::vector<std::vector<EdgeEnd>> sorted(std::size_t(std::max(1, settle_threads)));
    parallel_for_chunks(vertex_count, settle_threads, [&](int, std::size_t begin, std::size_t end, int worker) {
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

SharedArray<SmoothNeighbours> build_smooth_adjacency(const Scene& scene, const SurfaceTopology& topology, int threads) {
    const std::size_t n = scene.triangles.size();
    // Every entry is written once: an edge shared with a larger triangle by this triangle, for both
    // sides; one shared with a smaller triangle by that one. So any thread count gives the same,
    // and the array needs no filling first.
    return SharedArray<SmoothNeighbours>::constructed(n, [&](SmoothNeighbours* neighbours) {
      parallel_for_chunks(n, threads, [&](int, std::size_t begin, std::size_t end, int) {
        for (std::size_t t = begin; t < end; ++t)
            for (int e = 0; e < 3; ++e) {
                const std::int32_t other = topology.partner[3 * t + std::size_t(e)];
                const std::size_t u = other >= 0 ? std::size_t(other >> 2) : t;
                if (other == SurfaceTopology::unshared) {
                    neighbours[t][std::size_t(e)] = Scene::open_edge;
                } else if (u == t) {  // shared by many, or with its own triangle: a crease
                    neighbours[t][std::size_t(e)] = Scene::crease_edge;
                } else if (u > t) {
                    const bool joined = smooth_edge(scene, std::int32_t(t << 2 | std::size_t(e)), other);
                    neighbours[t][std::size_t(e)] = joined ? std::int32_t(u) : Scene::crease_edge;
                    neighbours[u][std::size_t(other & 3)] = joined ? std::int32_t(t) : Scene::crease_edge;
                }
            }
      });
    }, scene.memory);
}

}  // namespace adaptive
