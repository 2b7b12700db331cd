// The vector lighting, written once against a lane type `V` and included by lighting.cpp once per
// instruction set (inside a namespace that defines V and LANES_TARGET). Every lane runs the float
// operations of power_of and light_contribution in their order, with no FMA: the same bits as the
// scalar code on any x86-64 CPU.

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

// contributions_of's colours as r, g, b, or with `parts` (SPEC 12) the lit and specular parts as
// r, g, b and sr, sg, sb. Returns the lanes (bit j: lane j) of point or spot lights whose squared
// distance leaves float's normal range (far_or_near): their values here are not used, the scalar
// code forms them in double.
LANES_TARGET inline int contributions_of(const LaneInputs& in, float* r, float* g, float* b, float* sr = nullptr,
                                         float* sg = nullptr, float* sb = nullptr) {
    const V::F zero = V::zero();
    const V::F one = V::set(1.f);
    const V::F dx = V::sub(in.lx, in.px), dy = V::sub(in.ly, in.py), dz = V::sub(in.lz, in.pz);
    const V::F squared = V::add(V::add(V::mul(dx, dx), V::mul(dy, dy)), V::mul(dz, dz));
    const V::M normal_range = V::both(V::ge(squared, V::set(FLT_MIN)), V::not_greater(squared, V::set(FLT_MAX)));
    const int far_or_near = V::lane_bits(V::either(normal_range, in.sun)) ^ ((1 << V::width) - 1);
    const V::F distance = V::sqrt(squared);
    const V::M positive = V::gt(distance, zero);
    const V::F inverse = V::div(one, distance);
    V::F lx = V::select(positive, V::mul(dx, inverse), in.nx);
    V::F ly = V::select(positive, V::mul(dy, inverse), in.ny);
    V::F lz = V::select(positive, V::mul(dz, inverse), in.nz);
    lx = V::select(in.sun, in.tx, lx), ly = V::select(in.sun, in.ty, ly), lz = V::select(in.sun, in.tz, lz);
    const V::F denominator = V::add(V::add(in.k0, V::mul(in.k1, distance)), V::mul(V::mul(in.k2, distance), distance));
    const V::F tiny = V::set(1e-30f);  // std::max(denominator, tiny), NaN kept as it does
    const V::F clamped = V::select(V::lt(denominator, tiny), tiny, denominator);
    const V::F attenuation = V::select(in.sun, one, V::div(one, clamped));

    const V::F cos_angle = V::negate(V::add(V::add(V::mul(lx, in.sx), V::mul(ly, in.sy)), V::mul(lz, in.sz)));
    const V::M outside = V::both(in.cone, V::lt(cos_angle, in.cos_cutoff));
    const V::F facing = V::select(V::lt(cos_angle, zero), zero, cos_angle);
    const V::F spot = V::select(in.cone, power_of_lanes(facing, in.spot_exponent), one);
    const V::F factor = V::mul(attenuation, spot);
    const V::M nothing = V::either(outside, V::eq(factor, zero));

    const V::F n_dot_l = V::add(V::add(V::mul(in.nx, lx), V::mul(in.ny, ly)), V::mul(in.nz, lz));
    const V::M lit = V::gt(n_dot_l, zero);
    const V::F m_dot_raw = V::add(V::add(V::mul(in.rx, lx), V::mul(in.ry, ly)), V::mul(in.rz, lz));
    const V::F m_dot_l = V::select(V::lt(m_dot_raw, zero), zero, m_dot_raw);
    const V::M diffuse_on = V::both(lit, in.use_diffuse), specular_on = V::both(lit, in.use_specular);
    const V::F highlight = power_of_lanes(m_dot_l, in.shininess);

    if (sr != nullptr) {
        float* lit_out[3] = {r, g, b};
        float* specular_out[3] = {sr, sg, sb};
        for (int k = 0; k < 3; ++k) {
            V::F lit, specular;
            light_channel_parts(in, k, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing, lit, specular);
            V::store(lit_out[k], lit), V::store(specular_out[k], specular);
        }
        return far_or_near;
    }
    V::store(r, light_channel(in, 0, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing));
    V::store(g, light_channel(in, 1, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing));
    V::store(b, light_channel(in, 2, zero, n_dot_l, highlight, factor, diffuse_on, specular_on, nothing));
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

#if defined(LANES_TWO_POINTS)
// Lights [first, first + 8) at two points at once: lanes 0-7 for point a, 8-15 for point b.
LANES_TARGET inline int light_contributions_pair(const SurfacePoint& pa, const Material& ma, const std::uint8_t* ca,
                                                  const SurfacePoint& pb, const Material& mb, const std::uint8_t* cb,
                                                  const LightLanes& L, int first, Vec3* out_a, Vec3* out_b) {
    LaneInputs in;
#define X(lane, array) in.lane = V::twice(L.array.data() + first);
    LIGHT_LANES(X)
#undef X
#define X(lane, value)                                       \
    {                                                        \
        float low, high;                                     \
        {                                                    \
            [[maybe_unused]] const SurfacePoint& p = pa;     \
            [[maybe_unused]] const Material& m = ma;         \
            low = value;                                     \
        }                                                    \
        {                                                    \
            [[maybe_unused]] const SurfacePoint& p = pb;     \
            [[maybe_unused]] const Material& m = mb;         \
            high = value;                                    \
        }                                                    \
        in.lane = V::halves(low, high);                      \
    }
    POINT_LANES(X)
#undef X
    in.sun = V::mask_twice(L.is_sun.data() + first), in.cone = V::mask_twice(L.has_cone.data() + first);
    const std::uint8_t* const components[2] = {ca, cb};
    Vec3* const out[2] = {out_a, out_b};
    load_components(components, 2, first, L.count, in);
    return contributions_into(in, components, 2, first, L.count, out);
}
#endif
