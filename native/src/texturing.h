// Materials per pixel (SPEC 12; beyond the paper): the lighting is sampled and interpolated, the
// material's colour is read at every pixel. Texel lookup and the albedo T(p) that scales ka and kd.
#pragma once

#include <cstdint>
#include <vector>

#include "util/cpu_features.h"
#include "util/vector_math.h"

namespace adaptive {

struct Scene;
struct Triangle;
struct Material;

enum class TextureFilter : std::uint8_t { linear, closest };
enum class TextureExtension : std::uint8_t { repeat, extend, clip };

// A texture as the caller hands it in (borrowed): h x w texels, row 0 the top row, 3 or 4
// channels (alpha ignored), either sRGB-encoded bytes or linear floats.
struct TextureDesc {
    const std::uint8_t* bytes = nullptr;
    const float* floats = nullptr;
    int width = 0, height = 0, channels = 0;
};

// A material's diffuse texture: which texture, how it is filtered and extended.
struct TextureMap {
    std::int32_t texture = -1;  // -1: none
    TextureFilter filter = TextureFilter::linear;
    TextureExtension extension = TextureExtension::repeat;
};

// The textures of a frame and the sRGB decoding table their bytes go through.
struct Textures {
    std::vector<TextureDesc> list;
    float srgb_to_linear[256] = {};
    // Per texture, its texels decoded into linear RGBA floats (alpha 0), row by row, so that the vector
    // albedo reads a texel with one load; empty for textures above rgba_texels (their copy would cost
    // more to make than it saves).
    std::vector<std::vector<float>> rgba;
    static constexpr std::int64_t rgba_texels = std::int64_t(1) << 18;

    explicit Textures(std::vector<TextureDesc> textures = {});
    // The texel colours at (u[i], v[i]) for i in [0, n), linear, into out; `lookups` counts the
    // texels read.
    void sample(const TextureMap& map, const float* u, const float* v, int n, Vec3* out, std::int64_t& lookups) const;
};

// T(p) at pixels [x0, x1) of `row`, all showing triangle t, into out[0, x1 - x0): the texel colour
// (or 1) times the interpolated corner colour (or 1), clamped to [0, 1], from the barycentrics the
// shading takes there. Its vector code runs with `isa` (the same bytes with each).
void albedo_row(const Scene& scene, std::int32_t t, const Material& material, int row, int x0, int x1, Vec3* out,
                std::int64_t& lookups, InstructionSet isa);

}  // namespace adaptive
