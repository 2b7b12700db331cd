// The vector lighting, written once against a lane type `V` and included by lighting.cpp once per
// instruction set (inside a namespace that defines V and LANES_TARGET; with LANES_SAMPLES, also D,
// the double lanes of the set, for the sample lanes). Every lane runs the float operations of
// power_of and light_contribution in their order, with no FMA: the same bits as the scalar code on
// any x86-64 CPU.

// power_of on V::width lanes.
LANES_TARGET inline V::F power_of_lanes(V::F x, V::F y) {
    using namespace power_detail;
    const V::F one = V::set(1.f);
    const V::M tiny = V::lt(x, V::set(FLT_MIN));
    const V::F xs = V::select(tiny, V::mul(x, V::set(subnormal_scale)), x);
    const V::I bits = V::bits(xs);
    V::F e = V::to_float(V::sub_i(V::shift_right_23(bits), V::set_i(127)));
    e = V::select(tiny, V::sub(e, V::set(23.f)), e);
    V::F m = V::from_bits(V::or_i(V::and_i(bits, V::set_i(0x007FFFFF)), V::set_i(0x3F800000)));
    const V::M big = V::gt(m, V::set(sqrt2));
    m = V::select(big, V::mul(m, V::set(0.5f)), m);
    e = V::select(big, V::add(e, one), e);
    const V::F t = V::div(V::sub(m, one), V::add(m, one));
    const V::F t2 = V::mul(t, t);
    V::F series = V::set(log_series[0]);
    for (int k = 1; k < 6; ++k) series = V::add(V::mul(series, t2), V::set(log_series[k]));
    const V::F ln_part = V::mul(V::mul(V::mul(V::set(2.f), t), series), V::set(inverse_ln2));
    V::F z = V::mul(y, V::add(e, ln_part));
    const V::M too_small = V::lt(z, V::set(lowest_exponent));
    const V::M too_big = V::ge(z, V::set(highest_exponent));
    // Keep z in range where it is not used (and where x <= 0), so the integer steps stay defined.
    z = V::select(V::either(V::either(too_small, too_big), V::unordered(z, z)), V::zero(), z);
    const V::F n = V::floor(V::add(z, V::set(0.5f)));
    const V::F g = V::mul(V::sub(z, n), V::set(ln2));
    V::F p = V::set(exp_series[0]);
    for (int k = 1; k < 9; ++k) p = V::add(V::mul(p, g), V::set(exp_series[k]));
    const V::F scale = V::from_bits(V::shift_left_23(V::add_i(V::truncate(n), V::set_i(127))));
    V::F result = V::mul(p, scale);
    result = V::select(V::lt(result, V::set(FLT_MIN)), V::zero(), result);
    result = V::select(too_small, V::zero(), result);
    result = V::select(too_big, V::set(std::numeric_limits<float>::infinity()), result);
    // y == 0: 1; x <= 0 (or NaN): 0, as power_of.
    result = V::select(V::not_greater(x, V::zero()), V::zero(), result);
    return V::select(V::eq(y, V::zero()), one, result);
}

// light_contribution on V::width lanes, each with its own point, material, light and components.
struct LaneInputs {
    V::F px, py, pz, nx, ny, nz, rx, ry, rz;  // the point: position, normal, reflected eye vector
    V::F ka[3], kd[3], ks[3], shininess;      // the material
    V::F lx, ly, lz, tx, ty, tz, sx, sy, sz;  // the light: position, to_light (sun), spot direction
    V::F la[3], ld[3], ls[3], k0, k1, k2, cos_cutoff, spot_exponent;
    V::M sun, cone, use_ambient, use_diffuse, use_specular;
};

// One colour channel k: the sum in the scalar order (ambient, diffuse, specular), times the factor.
LANES_TARGET inline V::F light_channel(const LaneInputs& in, int k, V::F zero, V::F n_dot_l, V::F highlight, V::F factor,
                                       V::M diffuse_on, V::M specular_on, V::M nothing) {
    const V::F ambient = V::keep(V::mul(in.ka[k], in.la[k]), in.use_ambient);
    const V::F diffuse = V::keep(V::mul(in.kd[k], V::mul(in.ld[k], n_dot_l)), diffuse_on);
    const V::F specular = V::keep(V::mul(in.ks[k], V::mul(in.ls[k], highlight)), specular_on);
    return V::drop(V::mul(V::add(V::add(V::add(zero, ambient), diffuse), specular), factor), nothing);
}

// The same channel as two parts (SPEC 12): (ambient + diffuse) * factor into `lit`, specular * factor
// into `specular`, in light_contribution_parts' order.
LANES_TARGET inline void light_channel_parts(const LaneInputs& in, int k, V::F zero, V::F n_dot_l, V::F highlight,
                                             V::F factor, V::M diffuse_on, V::M specular_on, V::M nothing, V::F& lit,
                                             V::F& specular) {
    const V::F ambient = V::keep(V::mul(in.ka[k], in.la[k]), in.use_ambient);
    const V::F diffuse = V::keep(V::mul(in.kd[k], V::mul(in.ld[k], n_dot_l)), diffuse_on);
    const V::F highlit = V::keep(V::mul(in.ks[k], V::mul(in.ls[k], highlight)), specular_on);
    lit = V::drop(V::mul(V::add(V::add(zero, ambient), diffuse), factor), nothing);
    specular = V::drop(V::mul(highlit, factor), nothing);
}

// light_contribution on every lane into colour[0..2], or with `specular` (SPEC 12) its two parts:
// the lit part into colour and the specular part into specular[0..2]. Returns the lanes (bit j:
// lane j) of point or spot lights whose squared distance leaves float's normal range (far_or_near):
// their values here are not used, the scalar code forms them in double. Steps whose every lane would
// discard their result (every light a sun; no lane inside a cone; no specular lit where anything is)
// are not taken.
LANES_TARGET __attribute__((always_inline)) inline int contribution_channels(const LaneInputs& in, V::F* colour, V::F* specular = nullptr) {
    constexpr int all_lanes = (1 << V::width) - 1;
    const V::F zero = V::zero();
    const V::F one = V::set(1.f);
    V::F lx = in.tx, ly = in.ty, lz = in.tz, attenuation = one;
    int far_or_near = 0;
    if (V::lane_bits(in.sun) != all_lanes) {
        const V::F dx = V::sub(in.lx, in.px), dy = V::sub(in.ly, in.py), dz = V::sub(in.lz, in.pz);
        const V::F squared = V::add(V::add(V::mul(dx, dx), V::mul(dy, dy)), V::mul(dz, dz));
        const V::M normal_range = V::both(V::ge(squared, V::set(FLT_MIN)), V::not_greater(squared, V::set(FLT_MAX)));
        far_or_near = V::lane_bits(V::either(normal_range, in.sun)) ^ all_lanes;
        const V::F distance = V::sqrt(squared);
        const V::M positive = V::gt(distance, zero);
        const V::F inverse = V::div(one, distance);
        lx = V::select(in.sun, in.tx, V::select(positive, V::mul(dx, inverse), in.nx));
        ly = V::select(in.sun, in.ty, V::select(positive, V::mul(dy, inverse), in.ny));
        lz = V::select(in.sun, in.tz, V::select(positive, V::mul(dz, inverse), in.nz));
        const V::F denominator =
            V::add(V::add(in.k0, V::mul(in.k1, distance)), V::mul(V::mul(in.k2, distance), distance));
        const V::F tiny = V::set(1e-30f);  // std::max(denominator, tiny), NaN kept as it does
        const V::F clamped = V::select(V::lt(denominator, tiny), tiny, denominator);
        attenuation = V::select(in.sun, one, V::div(one, clamped));
    }

    const V::F cos_angle = V::negate(V::add(V::add(V::mul(lx, in.sx), V::mul(ly, in.sy)), V::mul(lz, in.sz)));
    const V::M outside = V::both(in.cone, V::lt(cos_angle, in.cos_cutoff));
    V::F spot = one;
    if ((V::lane_bits(in.cone) & ~V::lane_bits(outside)) != 0) {  // the outside lanes' values are dropped
        const V::F facing = V::select(V::lt(cos_angle, zero), zero, cos_angle);
        spot = V::select(in.cone, power_of_lanes(facing, in.spot_exponent), one);
    }
    const V::F factor = V::mul(attenuation, spot);
    const V::M nothing = V::either(outside, V::eq(factor, zero));

    const V::F n_dot_l = V::add(V::add(V::mul(in.nx, lx), V::mul(in.ny, ly)), V::mul(in.nz, lz));
    const V::M lit = V::gt(n_dot_l, zero);
    const V::M diffuse_on = V::both(lit, in.use_diffuse), specular_on = V::both(lit, in.use_specular);
    V::F highlight = zero;
    if ((V::lane_bits(specular_on) & ~V::lane_bits(nothing)) != 0) {
        const V::F m_dot_raw = V::add(V::add(V::mul(in.rx, lx), V::mul(in.ry, ly)), V::mul(in.rz, lz));
        const V::F m_dot_l = V::select(V::lt(m_dot_raw, zero), zero, m_dot_raw);
        highlight = power_of_lanes(m_dot_l, in.shininess);
    }

    for (int k = 0; k < 3; ++k) {
        if (specular != nullptr) {
            light_channel_parts(in, k, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing, colour[k],
                                specular[k]);
        } else {
            colour[k] = light_channel(in, k, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing);
        }
    }
    return far_or_near;
}

// contribution_channels into r, g, b (and sr, sg, sb with parts).
LANES_TARGET inline int contributions_of(const LaneInputs& in, float* r, float* g, float* b, float* sr = nullptr,
                                         float* sg = nullptr, float* sb = nullptr) {
    V::F colour[3], specular[3];
    const int far_or_near = contribution_channels(in, colour, sr != nullptr ? specular : nullptr);
    V::store(r, colour[0]), V::store(g, colour[1]), V::store(b, colour[2]);
    if (sr != nullptr) V::store(sr, specular[0]), V::store(sg, specular[1]), V::store(sb, specular[2]);
    return far_or_near;
}

// The lanes hold `points` points, V::width / points lanes each, lanes j of point g for light first + j.

// in's component masks from each point's components (lanes past the `count` lights: off).
LANES_TARGET inline void load_components(const std::uint8_t* const* components, int points, int first, int count,
                                         LaneInputs& in) {
    const int lanes = V::width / points;
    const std::uint8_t kinds[3] = {component_ambient, component_diffuse, component_specular};
    V::M* uses[3] = {&in.use_ambient, &in.use_diffuse, &in.use_specular};
    alignas(64) std::int32_t bits[V::width];
    for (int k = 0; k < 3; ++k) {
        for (int g = 0; g < points; ++g)
            for (int j = 0; j < lanes; ++j)
                bits[g * lanes + j] = first + j < count && (components[g][first + j] & kinds[k]) ? -1 : 0;
        *uses[k] = V::mask_of(bits);
    }
}

// contributions_of, into out[g][light] for each point g (Vec3{} where its components are 0).
LANES_TARGET inline int contributions_into(const LaneInputs& in, const std::uint8_t* const* components, int points,
                                            int first, int count, Vec3* const* out) {
    const int lanes = V::width / points;
    alignas(64) float r[V::width], g[V::width], b[V::width];
    const int far_or_near = contributions_of(in, r, g, b);
    for (int point = 0; point < points; ++point)
        for (int j = 0; j < lanes && first + j < count; ++j) {
            const int lane = point * lanes + j;
            out[point][first + j] = components[point][first + j] ? Vec3{r[lane], g[lane], b[lane]} : Vec3{};
        }
    return far_or_near;
}

// contributions_of's two parts at one point, into lit[light] and specular[light] (Vec3{} where its
// components are 0).
LANES_TARGET inline int contribution_parts_into(const LaneInputs& in, const std::uint8_t* components, int first,
                                                 int count, Vec3* lit, Vec3* specular) {
    alignas(64) float r[V::width], g[V::width], b[V::width], sr[V::width], sg[V::width], sb[V::width];
    const int far_or_near = contributions_of(in, r, g, b, sr, sg, sb);
    for (int j = 0; j < V::width && first + j < count; ++j) {
        const bool on = components[first + j] != 0;
        lit[first + j] = on ? Vec3{r[j], g[j], b[j]} : Vec3{};
        specular[first + j] = on ? Vec3{sr[j], sg[j], sb[j]} : Vec3{};
    }
    return far_or_near;
}

// The light arrays behind each light lane of LaneInputs, and the point and material values behind
// each point lane: `X(lane, source)` for each.
#define LIGHT_LANES(X)                                                                                   \
    X(lx, px) X(ly, py) X(lz, pz) X(tx, tx) X(ty, ty) X(tz, tz) X(sx, sx) X(sy, sy) X(sz, sz) X(la[0], ar) \
    X(la[1], ag) X(la[2], ab) X(ld[0], dr) X(ld[1], dg) X(ld[2], db) X(ls[0], sr) X(ls[1], sg) X(ls[2], sb)    \
    X(k0, k0) X(k1, k1) X(k2, k2) X(cos_cutoff, cos_cutoff) X(spot_exponent, spot_exponent)
#define POINT_LANES(X)                                                                                           \
    X(px, p.position.x) X(py, p.position.y) X(pz, p.position.z) X(nx, p.normal.x) X(ny, p.normal.y)             \
    X(nz, p.normal.z) X(rx, p.reflected.x) X(ry, p.reflected.y) X(rz, p.reflected.z) X(ka[0], m.ambient.x)      \
    X(ka[1], m.ambient.y) X(ka[2], m.ambient.z) X(kd[0], m.diffuse.x) X(kd[1], m.diffuse.y) X(kd[2], m.diffuse.z) \
    X(ks[0], m.specular.x) X(ks[1], m.specular.y) X(ks[2], m.specular.z) X(shininess, m.shininess)

// The lanes of lights [first, first + V::width) at one point.
LANES_TARGET inline LaneInputs one_point_inputs(const SurfacePoint& p, const Material& m, const LightLanes& L, int first,
                                                const std::uint8_t* components) {
    LaneInputs in;
#define X(lane, array) in.lane = V::load(L.array.data() + first);
    LIGHT_LANES(X)
#undef X
#define X(lane, value) in.lane = V::set(value);
    POINT_LANES(X)
#undef X
    in.sun = V::mask_of(L.is_sun.data() + first), in.cone = V::mask_of(L.has_cone.data() + first);
    load_components(&components, 1, first, L.count, in);
    return in;
}

// light_contribution for lights [first, first + V::width) at one point; returns contributions_of's
// far_or_near lanes, which the caller lights again in scalar.
LANES_TARGET inline int light_contributions_lanes(const SurfacePoint& p, const Material& m, const LightLanes& L,
                                                   int first, const std::uint8_t* components, Vec3* out) {
    return contributions_into(one_point_inputs(p, m, L, first, components), &components, 1, first, L.count, &out);
}

// light_contribution_parts for the same lights.
LANES_TARGET inline int light_contribution_parts_lanes(const SurfacePoint& p, const Material& m, const LightLanes& L,
                                                        int first, const std::uint8_t* components, Vec3* lit,
                                                        Vec3* specular) {
    return contribution_parts_into(one_point_inputs(p, m, L, first, components), components, first, L.count, lit,
                                   specular);
}

#if defined(LANES_SAMPLES)
// Samples across lanes (SampleLanes, one sample a lane), with D the double lanes of the same set.
static_assert(V::width == SampleLanes::width, "one sample a lane");

// The samples' lanes as groups of neighbouring lanes on one triangle (a row's pixels come in such
// stretches); lanes past the samples belong to the first group.
struct LaneGroups {
    // With up to this many groups, a value's lanes are put together by one broadcast and one blend
    // a group; with more (samples scattered over triangles), through memory.
    static constexpr int blended = 6;
    int count = 0;
    int first[V::width];  // the group's first lane
    int bits[V::width];   // its lanes (bit j: lane j)
    V::M lanes[blended];  // the same as lane masks, where blended
    int lane_group[V::width];

    LANES_TARGET explicit LaneGroups(const SampleLanes& s) {
        for (int j = 0; j < V::width; ++j) {
            if (j < s.count && (j == 0 || s.triangle[j] != s.triangle[j - 1])) first[count] = j, bits[count] = 0, ++count;
            const int g = j < s.count ? count - 1 : 0;
            bits[g] |= 1 << j, lane_group[j] = g;
        }
        if (count <= blended)
            for (int g = 0; g < count; ++g) lanes[g] = V::of_bits(bits[g]);
    }
};

// Lanes of the samples' surface points, and the same values in memory for the lanes the scalar code
// finishes (a cancelled normal, a far light, a shadow ray).
struct PointLanes {
    V::F px, py, pz, nx, ny, nz, vx, vy, vz, rx, ry, rz;
};
struct PointValues {
    alignas(64) float px[V::width], py[V::width], pz[V::width], nx[V::width], ny[V::width], nz[V::width];
    alignas(64) float vx[V::width], vy[V::width], vz[V::width], rx[V::width], ry[V::width], rz[V::width];
    SurfacePoint at(int j) const {
        return {{px[j], py[j], pz[j]}, {nx[j], ny[j], nz[j]}, {vx[j], vy[j], vz[j]}, {rx[j], ry[j], rz[j]}};
    }
};

// value(lane) at every lane, asked once a group (of its first lane).
template <typename Value>
LANES_TARGET inline V::F lanes_of(const LaneGroups& groups, Value&& value) {
    if (groups.count <= LaneGroups::blended) {
        V::F v = V::set(value(0));
        for (int g = 1; g < groups.count; ++g) v = V::select(groups.lanes[g], V::set(value(groups.first[g])), v);
        return v;
    }
    alignas(64) float v[V::width];
    for (int j = 0; j < V::width; ++j) v[j] = value(groups.first[groups.lane_group[j]]);
    return V::load(v);
}

// The same in D's lanes: lanes [first, first + D::width).
template <typename Value>
LANES_TARGET inline D::F double_lanes_of(const LaneGroups& groups, int first, Value&& value) {
    D::F v = D::set(value(0));
    for (int g = 1; g < groups.count; ++g) {
        const int bits = (groups.bits[g] >> first) & ((1 << D::width) - 1);
        if (bits != 0) v = D::select(D::of_bits(bits), D::set(value(groups.first[g])), v);
    }
    return v;
}

// shaded_barycentrics at every lane, in D's double lanes, rounded to float into b.
LANES_TARGET inline void barycentric_lanes(const SampleLanes& s, const LaneGroups& groups, V::F b[3]) {
    alignas(64) double px[V::width], py[V::width], out[3][V::width];
    for (int j = 0; j < V::width; ++j) {
        const int lane = j < s.count ? j : 0;
        px[j] = s.column[lane] + 0.5, py[j] = s.row[lane] + 0.5;
    }
    const D::F zero = D::set(0.0), one = D::set(1.0);
    for (int first = 0; first < V::width; first += D::width) {
        const D::F x = D::load(px + first), y = D::load(py + first);
        D::F u[3];
        for (int k = 0; k < 3; ++k) {
            D::F coefficient[3];
            for (int c = 0; c < 3; ++c)
                coefficient[c] = double_lanes_of(groups, first, [&](int j) { return s.triangle[j]->bary[k][c]; });
            u[k] = D::add(D::add(D::mul(coefficient[0], x), D::mul(coefficient[1], y)), coefficient[2]);
        }
        const D::F sum = D::add(D::add(u[0], u[1]), u[2]);
        const D::F inverse = D::select(D::eq(sum, zero), zero, D::div(one, sum));
        for (D::F& v : u) {
            v = D::mul(v, inverse);
            v = D::select(D::lt(v, zero), zero, v);  // std::max(v, 0.0): NaN and -0 kept
        }
        const D::F clamped_sum = D::add(D::add(u[0], u[1]), u[2]);
        const D::F clamped_inverse = D::select(D::gt(clamped_sum, zero), D::div(one, clamped_sum), zero);
        for (int k = 0; k < 3; ++k) D::store(out[k] + first, D::mul(u[k], clamped_inverse));
    }
    for (int k = 0; k < 3; ++k) b[k] = V::from_doubles(out[k]);
}

// normalize_or's test and scale: 1 / length, and the lanes where the length is positive and finite.
LANES_TARGET inline V::F inverse_length(V::F x, V::F y, V::F z, V::M& usable) {
    const V::F len = V::sqrt(V::add(V::add(V::mul(x, x), V::mul(y, y)), V::mul(z, z)));
    usable = V::both(V::gt(len, V::zero()), V::lt(len, V::set(std::numeric_limits<float>::infinity())));
    return V::div(V::set(1.f), len);
}

// Coordinate `axis` of the triangles' corners (or corner normals) blended by the barycentrics b, in
// surface_point's order.
LANES_TARGET inline V::F blend_lanes(const SampleLanes& s, const LaneGroups& groups, const Vec3 (Triangle::*corners)[3],
                                     int axis, const V::F b[3]) {
    V::F sum = V::zero();
    for (int k = 0; k < 3; ++k) {
        const V::F v = lanes_of(groups, [&](int j) { return (s.triangle[j]->*corners)[k][axis]; });
        sum = k == 0 ? V::mul(v, b[0]) : V::add(sum, V::mul(v, b[k]));
    }
    return sum;
}

// surface_point at every lane (values also into `values`).
LANES_TARGET inline PointLanes point_lanes(const Scene& scene, const SampleLanes& s, const LaneGroups& groups,
                                           PointValues& values) {
    V::F b[3];
    barycentric_lanes(s, groups, b);
    PointLanes p;
    p.px = blend_lanes(s, groups, &Triangle::corner, 0, b), p.py = blend_lanes(s, groups, &Triangle::corner, 1, b);
    p.pz = blend_lanes(s, groups, &Triangle::corner, 2, b);
    const Camera& cam = scene.camera;
    p.vx = V::set(cam.view_axis.x), p.vy = V::set(cam.view_axis.y), p.vz = V::set(cam.view_axis.z);
    if (!cam.orthographic) {
        const V::F ex = V::sub(V::set(cam.eye.x), p.px), ey = V::sub(V::set(cam.eye.y), p.py),
                   ez = V::sub(V::set(cam.eye.z), p.pz);
        V::M usable;
        const V::F r = inverse_length(ex, ey, ez, usable);
        p.vx = V::select(usable, V::mul(ex, r), p.vx), p.vy = V::select(usable, V::mul(ey, r), p.vy);
        p.vz = V::select(usable, V::mul(ez, r), p.vz);
    }
    const V::F ix = blend_lanes(s, groups, &Triangle::normal, 0, b), iy = blend_lanes(s, groups, &Triangle::normal, 1, b),
               iz = blend_lanes(s, groups, &Triangle::normal, 2, b);
    V::M usable;
    const V::F r = inverse_length(ix, iy, iz, usable);
    p.nx = V::mul(ix, r), p.ny = V::mul(iy, r), p.nz = V::mul(iz, r);
    const V::F twice_cos = V::mul(V::set(2.f), V::add(V::add(V::mul(p.nx, p.vx), V::mul(p.ny, p.vy)), V::mul(p.nz, p.vz)));
    p.rx = V::sub(V::mul(p.nx, twice_cos), p.vx), p.ry = V::sub(V::mul(p.ny, twice_cos), p.vy);
    p.rz = V::sub(V::mul(p.nz, twice_cos), p.vz);
#define POINT_VALUES(X) X(px) X(py) X(pz) X(nx) X(ny) X(nz) X(vx) X(vy) X(vz) X(rx) X(ry) X(rz)
#define X(v) V::store(values.v, p.v);
    POINT_VALUES(X)
#undef X
#undef POINT_VALUES
    const int cancelled = ~V::lane_bits(usable) & ((1 << s.count) - 1);
    if (cancelled != 0) {  // the corner normals cancel: as surface_point, by the face
        for (int bits = cancelled; bits != 0; bits &= bits - 1) {
            const int j = __builtin_ctz(unsigned(bits));
            const Vec3 view{values.vx[j], values.vy[j], values.vz[j]};
            const Vec3 n = normalize_or(s.triangle[j]->face_normal, view);
            const Vec3 reflected = n * (2.f * dot(n, view)) - view;
            values.nx[j] = n.x, values.ny[j] = n.y, values.nz[j] = n.z;
            values.rx[j] = reflected.x, values.ry[j] = reflected.y, values.rz[j] = reflected.z;
        }
        p.nx = V::load(values.nx), p.ny = V::load(values.ny), p.nz = V::load(values.nz);
        p.rx = V::load(values.rx), p.ry = V::load(values.ry), p.rz = V::load(values.rz);
    }
    return p;
}

// Channel k of a colour of the samples' materials.
LANES_TARGET inline V::F material_lanes(const SampleLanes& s, const LaneGroups& groups, const Vec3 Material::*field,
                                        int k) {
    return lanes_of(groups, [&](int j) { return (s.material[j]->*field)[k]; });
}

// The lights' sums over lanes at least one light reaches (light_sample_lanes).
LANES_TARGET inline void light_lit_lanes(const Scene& scene, const LightLanes& L, const SampleLanes& s,
                                         const LaneGroups& groups, LaneShadows* shadows, bool parts, V::F* sum,
                                         V::F* specular_sum) {
    PointValues values;
    LaneInputs in;
    {
        const PointLanes p = point_lanes(scene, s, groups, values);
        in.px = p.px, in.py = p.py, in.pz = p.pz, in.nx = p.nx, in.ny = p.ny, in.nz = p.nz;
        in.rx = p.rx, in.ry = p.ry, in.rz = p.rz;
    }
    for (int k = 0; k < 3; ++k) {
        in.ka[k] = material_lanes(s, groups, &Material::ambient, k);
        in.kd[k] = material_lanes(s, groups, &Material::diffuse, k);
        in.ks[k] = material_lanes(s, groups, &Material::specular, k);
    }
    in.shininess = lanes_of(groups, [&](int j) { return s.material[j]->shininess; });

    const int samples = (1 << s.count) - 1, every_lane = (1 << V::width) - 1;
    for (int l = 0; l < L.count; ++l) {
        // The lanes lit at all (on) and by each component, from each group's components.
        int on = 0, ambient = 0, diffuse = 0, specular_lit = 0;
        for (int g = 0; g < groups.count; ++g) {
            const int components = s.components[groups.first[g]][l], bits = groups.bits[g] & samples;
            on |= components != 0 ? bits : 0;
            ambient |= components & component_ambient ? bits : 0;
            diffuse |= components & component_diffuse ? bits : 0;
            specular_lit |= components & component_specular ? bits : 0;
        }
        if (on == 0) continue;
        in.use_ambient = V::of_bits(ambient), in.use_diffuse = V::of_bits(diffuse);
        in.use_specular = V::of_bits(specular_lit);
#define X(lane, array) in.lane = V::set(L.array[std::size_t(l)]);
        LIGHT_LANES(X)
#undef X
        in.sun = V::of_bits(L.is_sun[std::size_t(l)] ? every_lane : 0);
        in.cone = V::of_bits(L.has_cone[std::size_t(l)] ? every_lane : 0);
        V::F colour[3], specular[3];
        const int far_or_near = contribution_channels(in, colour, parts ? specular : nullptr) & on;
        const Light& light = scene.lights[std::size_t(l)];
        const bool shadowed = shadows != nullptr && light.shadow;
        if (far_or_near != 0 || shadowed) {
            alignas(64) float c[3][V::width], sp[3][V::width];
            for (int k = 0; k < 3; ++k) V::store(c[k], colour[k]), V::store(sp[k], parts ? specular[k] : V::zero());
            for (int bits = far_or_near; bits != 0; bits &= bits - 1) {  // lit again in double
                const int j = __builtin_ctz(unsigned(bits));
                const std::uint8_t components = s.components[j][l];
                Vec3 a, b;
                if (parts) light_contribution_parts(values.at(j), *s.material[j], light, components, a, b);
                else a = light_contribution(values.at(j), *s.material[j], light, components);
                c[0][j] = a.x, c[1][j] = a.y, c[2][j] = a.z, sp[0][j] = b.x, sp[1][j] = b.y, sp[2][j] = b.z;
            }
            if (shadowed) {
                shadows->rays_begin();
                for (int bits = on; bits != 0; bits &= bits - 1) {
                    const int j = __builtin_ctz(unsigned(bits));
                    const Vec3 contribution{c[0][j] + sp[0][j], c[1][j] + sp[1][j], c[2][j] + sp[2][j]};
                    if (shadows->blocked(j, l, values.at(j), contribution)) on &= ~(1 << j);
                }
                shadows->rays_end();
            }
            for (int k = 0; k < 3; ++k) colour[k] = V::load(c[k]), specular[k] = V::load(sp[k]);
        }
        const V::M lit = V::of_bits(on);
        for (int k = 0; k < 3; ++k) {
            sum[k] = V::select(lit, V::add(sum[k], colour[k]), sum[k]);
            if (parts) specular_sum[k] = V::select(lit, V::add(specular_sum[k], specular[k]), specular_sum[k]);
        }
    }
}

LANES_TARGET inline void light_sample_lanes(const Scene& scene, const LightLanes& L, const SampleLanes& s,
                                            LaneShadows* shadows, Vec3* colour_out, Vec3* specular_out) {
    const LaneGroups groups(s);
    const bool parts = specular_out != nullptr;
    V::F sum[3], specular_sum[3];
    for (int k = 0; k < 3; ++k) {
        sum[k] = parts ? V::zero() : material_lanes(s, groups, &Material::base, k);
        specular_sum[k] = V::zero();
    }
    const int samples = (1 << s.count) - 1;
    // Lanes that no light reaches (no lights, or triangles facing away from all) keep their base:
    // their surface points are not needed.
    bool any_lit = false;
    for (int l = 0; l < L.count && !any_lit; ++l)
        for (int g = 0; g < groups.count; ++g)
            any_lit = any_lit || (s.components[groups.first[g]][l] != 0 && (groups.bits[g] & samples) != 0);
    if (any_lit) light_lit_lanes(scene, L, s, groups, shadows, parts, sum, specular_sum);
    alignas(64) float out[6][V::width];
    const V::F zero = V::zero(), one = V::set(1.f), largest = V::set(FLT_MAX);
    for (int k = 0; k < 3; ++k) {
        if (parts) {  // std::fmin(v, FLT_MAX): NaN to FLT_MAX
            V::store(out[k], V::select(V::lt(sum[k], largest), sum[k], largest));
            V::store(out[3 + k], V::select(V::lt(specular_sum[k], largest), specular_sum[k], largest));
        } else {  // saturate: NaN to 0
            V::store(out[k], V::select(V::gt(sum[k], zero), V::select(V::lt(sum[k], one), sum[k], one), zero));
        }
    }
    for (int j = 0; j < s.count; ++j) {
        colour_out[j] = {out[0][j], out[1][j], out[2][j]};
        if (parts) specular_out[j] = {out[3][j], out[4][j], out[5][j]};
    }
}
#endif
