// Static geometry set up once: what a frame derives from its triangle arrays and camera alone (the
// triangles' screen planes, the smooth adjacency, the visibility buffer), kept for the next frame
// by the caller, since the core holds no state of its own. Safe to share between threads.
#pragma once

#include <memory>
#include <mutex>
#include <vector>

#include "scene.h"
#include "shadows.h"
#include "visibility.h"

namespace adaptive {

class GeometryCache {
public:
    struct Entry;

    // What the kept frame offers a frame with description `desc`.
    struct Kept {
        std::shared_ptr<const Entry> from;
        // The same corner positions, byte for byte: the surface topology.
        bool same_positions = false;
        std::shared_ptr<const SurfaceTopology> topology;  // null until a frame with surface spans built it
        // With the same casts_shadow and camera position too: the shadow casters' BVH, which is
        // camera-relative (null until a frame with shadows built it).
        std::shared_ptr<const ShadowCasters> shadow_casters;
        // Also the same normals, material and object indices and camera: everything below.
        bool same_geometry = false;
        SharedArray<Triangle> triangles;
        std::int32_t largest_material = -1;
        SharedArray<SmoothNeighbours> smooth_neighbours;  // empty until a frame with surface spans built it
        std::shared_ptr<const VisibilityBuffer> visibility;
    };

    Kept find(const SceneDesc& desc) const;
    // Keeps what the frame of `desc` used (`used`: `kept` with what the frame built filled in) in
    // place of the kept frame.
    void keep(const SceneDesc& desc, const Kept& kept, Kept used);

private:
    mutable std::mutex mutex_;
    std::shared_ptr<const Entry> entry_;
};

}  // namespace adaptive
