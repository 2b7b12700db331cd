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

// light_contribution for lights [first, first + V::width).
LANES_TARGET inline void light_contributions_lanes(const SurfacePoint& p, const Material& mat, const LightLanes& L,
                                                   int first, const std::uint8_t* components, Vec3* out) {
    constexpr int width = V::width;
#define load(v) V::load((v).data() + first)
    const V::F zero = V::zero();
    const V::F one = V::set(1.f);
    const V::M sun = V::mask_of(L.is_sun.data() + first), cone = V::mask_of(L.has_cone.data() + first);
    // Components per lane: ambient, diffuse and specular bits as lane masks.
    alignas(64) std::int32_t amb[width], dif[width], spe[width];
    for (int k = 0; k < width; ++k) {
        const std::uint8_t c = first + k < L.count ? components[first + k] : 0;
        amb[k] = (c & component_ambient) ? -1 : 0, dif[k] = (c & component_diffuse) ? -1 : 0;
        spe[k] = (c & component_specular) ? -1 : 0;
    }
    const V::M use_ambient = V::mask_of(amb), use_diffuse = V::mask_of(dif), use_specular = V::mask_of(spe);

    const V::F dx = V::sub(load(L.px), V::set(p.position.x));
    const V::F dy = V::sub(load(L.py), V::set(p.position.y));
    const V::F dz = V::sub(load(L.pz), V::set(p.position.z));
    const V::F distance = V::sqrt(V::add(V::add(V::mul(dx, dx), V::mul(dy, dy)), V::mul(dz, dz)));
    const V::M positive = V::gt(distance, zero);
    const V::F inverse = V::div(one, distance);
    V::F lx = V::select(positive, V::mul(dx, inverse), V::set(p.normal.x));
    V::F ly = V::select(positive, V::mul(dy, inverse), V::set(p.normal.y));
    V::F lz = V::select(positive, V::mul(dz, inverse), V::set(p.normal.z));
    lx = V::select(sun, load(L.tx), lx), ly = V::select(sun, load(L.ty), ly), lz = V::select(sun, load(L.tz), lz);
    const V::F denominator = V::add(V::add(load(L.k0), V::mul(load(L.k1), distance)),
                                    V::mul(V::mul(load(L.k2), distance), distance));
    const V::F tiny = V::set(1e-30f);  // std::max(denominator, tiny), NaN kept as it does
    const V::F clamped = V::select(V::lt(denominator, tiny), tiny, denominator);
    const V::F attenuation = V::select(sun, one, V::div(one, clamped));

    const V::F cos_angle = V::negate(V::add(V::add(V::mul(lx, load(L.sx)), V::mul(ly, load(L.sy))), V::mul(lz, load(L.sz))));
    const V::M outside = V::both(cone, V::lt(cos_angle, load(L.cos_cutoff)));
    const V::F facing = V::select(V::lt(cos_angle, zero), zero, cos_angle);
    const V::F spot = V::select(cone, power_of_lanes(facing, load(L.spot_exponent)), one);
    const V::F factor = V::mul(attenuation, spot);
    const V::M nothing = V::either(outside, V::eq(factor, zero));

    const V::F n_dot_l = V::add(V::add(V::mul(V::set(p.normal.x), lx), V::mul(V::set(p.normal.y), ly)),
                                V::mul(V::set(p.normal.z), lz));
    const V::M lit = V::gt(n_dot_l, zero);
    const V::F m_dot_raw = V::add(V::add(V::mul(V::set(p.reflected.x), lx), V::mul(V::set(p.reflected.y), ly)),
                                  V::mul(V::set(p.reflected.z), lz));
    const V::F m_dot_l = V::select(V::lt(m_dot_raw, zero), zero, m_dot_raw);
    const V::M diffuse_on = V::both(lit, use_diffuse), specular_on = V::both(lit, use_specular);
    const V::F highlight = power_of_lanes(m_dot_l, V::set(mat.shininess));

    // One colour channel: the sum in the scalar order (ambient, diffuse, specular), times the factor.
#define channel(ka, kd, ks, la, ld, ls)                                                                 \
    V::drop(V::mul(V::add(V::add(V::add(zero, V::keep(V::mul(V::set(ka), load(la)), use_ambient)),         \
                                 V::keep(V::mul(V::set(kd), V::mul(load(ld), n_dot_l)), diffuse_on)),       \
                          V::keep(V::mul(V::set(ks), V::mul(load(ls), highlight)), specular_on)),           \
                   factor),                                                                              \
            nothing)
    alignas(64) float r[width], g[width], b[width];
    V::store(r, channel(mat.ambient.x, mat.diffuse.x, mat.specular.x, L.ar, L.dr, L.sr));
    V::store(g, channel(mat.ambient.y, mat.diffuse.y, mat.specular.y, L.ag, L.dg, L.sg));
    V::store(b, channel(mat.ambient.z, mat.diffuse.z, mat.specular.z, L.ab, L.db, L.sb));
#undef channel
#undef load
    for (int k = 0; k < width && first + k < L.count; ++k)
        out[first + k] = components[first + k] ? Vec3{r[k], g[k], b[k]} : Vec3{};
}
