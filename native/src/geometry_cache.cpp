#include "geometry_cache.h"

#include <algorithm>
#include <cstring>

namespace adaptive {

// The kept frame's arrays (the key, compared byte for byte) and what was built from them.
struct GeometryCache::Entry {
    std::shared_ptr<const std::vector<float>> positions, normals;
    std::shared_ptr<const std::vector<double>> positions_double;  // float64 positions; then `positions` is null
    std::shared_ptr<const std::vector<std::int32_t>> material, object;  // object: null when none was given
    std::shared_ptr<const std::vector<std::uint8_t>> casts_shadow;      // null when none was given
    CameraDesc camera;
    Vec3d origin;  // camera_position(camera): what the camera-relative products are relative to
    Kept products;
};

namespace {

template <typename T>
bool same_array(const std::shared_ptr<const std::vector<T>>& kept, const T* data, std::size_t count) {
    if (kept == nullptr) return data == nullptr;
    return data != nullptr && kept->size() == count && (count == 0 || std::memcmp(kept->data(), data, count * sizeof(T)) == 0);
}

template <typename T>
std::shared_ptr<const std::vector<T>> copy_of(const T* data, std::size_t count) {
    if (data == nullptr) return nullptr;
    return std::make_shared<const std::vector<T>>(data, data + count);
}

bool same_point(const Vec3d& a, const Vec3d& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_camera(const CameraDesc& a, const CameraDesc& b) {
    return std::memcmp(&a.world_to_camera, &b.world_to_camera, sizeof a.world_to_camera) == 0 &&
           std::memcmp(&a.projection, &b.projection, sizeof a.projection) == 0 && a.width == b.width &&
           a.height == b.height;
}

}  // namespace

GeometryCache::Kept GeometryCache::find(const SceneDesc& desc) const {
    Kept kept;
    {
        std::lock_guard<std::mutex> lock(mutex_);
        kept.from = entry_;
    }
    const Entry* e = kept.from.get();
    if (e == nullptr) return kept;
    const std::size_t n = desc.triangle_count;
    kept.same_positions = same_array(e->positions, desc.triangles, 9 * n) &&
                          same_array(e->positions_double, desc.triangles_double, 9 * n);
    if (!kept.same_positions) return kept;
    kept.topology = e->products.topology;  // from the world-space positions: any camera
    // The casters are camera-relative (SPEC 2): a camera that moved needs them built again.
    if (same_array(e->casts_shadow, desc.casts_shadow, n) && same_point(e->origin, camera_position(desc.camera)))
        kept.shadow_casters = e->products.shadow_casters;
    kept.same_geometry = same_camera(e->camera, desc.camera) && same_array(e->normals, desc.normals, 9 * n) &&
                         same_array(e->material, desc.material, n) && same_array(e->object, desc.object, n);
    if (!kept.same_geometry) return kept;
    kept.triangles = e->products.triangles;
    kept.largest_material = e->products.largest_material;
    kept.smooth_neighbours = e->products.smooth_neighbours;
    kept.visibility = e->products.visibility;
    return kept;
}

void GeometryCache::keep(const SceneDesc& desc, const Kept& kept, Kept used) {
    auto entry = std::make_shared<Entry>();
    const std::size_t n = desc.triangle_count;
    const Entry* from = kept.from.get();
    entry->positions = kept.same_positions ? from->positions : copy_of(desc.triangles, 9 * n);
    entry->positions_double = kept.same_positions ? from->positions_double : copy_of(desc.triangles_double, 9 * n);
    entry->casts_shadow = kept.same_positions && same_array(from->casts_shadow, desc.casts_shadow, n)
                              ? from->casts_shadow
                              : copy_of(desc.casts_shadow, n);
    if (kept.same_geometry) {
        entry->normals = from->normals;
        entry->material = from->material;
        entry->object = from->object;
    } else {
        entry->normals = copy_of(desc.normals, 9 * n);
        entry->material = copy_of(desc.material, n);
        entry->object = copy_of(desc.object, n);
        used.largest_material = -1;
        if (entry->material)
            for (std::int32_t m : *entry->material) used.largest_material = std::max(used.largest_material, m);
    }
    entry->camera = desc.camera;
    entry->origin = camera_position(desc.camera);
    used.from = nullptr;
    entry->products = std::move(used);
    std::lock_guard<std::mutex> lock(mutex_);
    entry_ = std::move(entry);
}

}  // namespace adaptive
