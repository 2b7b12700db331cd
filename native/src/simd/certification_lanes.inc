// Certification's passes over lights (certification.cpp), written once against a lane type `D` and
// included once per instruction set, inside a namespace that defines D and LANES_TARGET. Each of
// D's operations is one IEEE operation per lane: every set gives the bits of the plain one.

#include "simd/double_power.inc"

// std::max and std::min, in their order of operands.
LANES_TARGET D::F lane_max(D::F a, D::F b) { return D::select(D::lt(a, b), b, a); }
LANES_TARGET D::F lane_min(D::F a, D::F b) { return D::select(D::lt(b, a), b, a); }
// add_angles' test: where the angle of cosine c and sine s is below pi.
LANES_TARGET D::M below_pi(D::F c, D::F s) {
    const D::F zero = D::set(0.0);
    return D::either(D::gt(s, zero), D::both(D::eq(s, zero), D::gt(c, zero)));
}

// cos_between of cones a and l, lane by lane (axes, cosine and sine of the radius, no cone where
// *_all): lo and hi of the float dot product of their directions.
LANES_TARGET void cos_range(D::F ax, D::F ay, D::F az, D::F ac, D::F as, D::M a_all, D::F lx, D::F ly, D::F lz, D::F lc,
                            D::F ls, D::M l_all, double* lo, double* hi) {
    using F = D::F;
    const F zero = D::set(0.0), one = D::set(1.0);
    const F cr = D::sub(D::mul(ac, lc), D::mul(as, ls)), sr = D::add(D::mul(as, lc), D::mul(ac, ls));
    const D::M any = D::either(D::either(a_all, l_all), D::inverse(below_pi(cr, sr)));
    const F dot = D::add(D::add(D::mul(ax, lx), D::mul(ay, ly)), D::mul(az, lz));
    const F c = lane_max(lane_min(dot, one), D::set(-1.0));  // std::clamp's order
    const F s = D::sqrt(lane_max(zero, D::sub(one, D::mul(c, c))));
    const F h = D::select(D::le(D::sub(D::mul(s, cr), D::mul(c, sr)), zero), one, D::add(D::mul(c, cr), D::mul(s, sr)));
    const F l = D::select(D::lt(D::add(D::mul(s, cr), D::mul(c, sr)), zero), D::set(-1.0), D::sub(D::mul(c, cr), D::mul(s, sr)));
    D::store(lo, D::select(any, D::set(-1.0 - cosine_slack), D::sub(l, D::set(cosine_slack))));
    D::store(hi, D::select(any, D::set(1.0 + cosine_slack), D::add(h, D::set(cosine_slack))));
}

// Narrows the range [*lo, *hi] a cone gave (where `usable`) to a blend's: the blend's unnormalised
// cosine lies in [low, high], and the blend's length in [shortest, 1] (so a negative low and a
// positive high grow by 1 / shortest), give or take `slack`. The narrower of the two holds.
LANES_TARGET void narrow_to_blend(D::F low, D::F high, D::F shortest, D::F slack, D::M usable, double* lo, double* hi) {
    const D::F zero = D::set(0.0);
    const D::F blend_lo = D::select(D::lt(low, zero), D::div(low, shortest), low);
    const D::F blend_hi = D::select(D::lt(high, zero), high, D::div(high, shortest));
    const D::F cone_lo = D::load(lo), cone_hi = D::load(hi);
    D::store(lo, D::select(usable, lane_max(cone_lo, D::sub(blend_lo, slack)), cone_lo));
    D::store(hi, D::select(usable, lane_min(cone_hi, D::add(blend_hi, slack)), cone_hi));
}

// The same against a cone shared by every lane.
LANES_TARGET void cos_range(const ConeLanes& a, D::F lx, D::F ly, D::F lz, D::F lc, D::F ls, D::M l_all, double* lo,
                            double* hi) {
    cos_range(D::set(a.x), D::set(a.y), D::set(a.z), D::set(a.cos_r), D::set(a.sin_r), D::all(a.all), lx, ly, lz, lc, ls,
              l_all, lo, hi);
}

// The per-light ranges of the D::width lights from `first` over the hull: attenuation, spot
// cosine, N.L and M.L, into out's lanes from `lane`. (The light arrays are padded to whole blocks.)
LANES_TARGET void light_ranges_lanes(const CertifierLights& in, const HullGeometry& g, int first, LightRanges& out, int lane) {
    using F = D::F;
    using M = D::M;
    const F zero = D::set(0.0), one = D::set(1.0);
    const F ox = D::load(in.x.data() + first), oy = D::load(in.y.data() + first), oz = D::load(in.z.data() + first);
    // The directions from the hull's points to each light, and their distances.
    F ux[SurfacePoints::capacity], uy[SurfacePoints::capacity], uz[SurfacePoints::capacity];
    F sum_x = zero, sum_y = zero, sum_z = zero, farthest = zero;
    M bad = D::all(false);
    for (int k = 0; k < g.n; ++k) {
        const F tx = D::sub(ox, D::set(g.px[k])), ty = D::sub(oy, D::set(g.py[k])), tz = D::sub(oz, D::set(g.pz[k]));
        const F d = D::sqrt(D::add(D::add(D::mul(tx, tx), D::mul(ty, ty)), D::mul(tz, tz)));
        const F inv = D::div(one, d);
        ux[k] = D::mul(tx, inv), uy[k] = D::mul(ty, inv), uz[k] = D::mul(tz, inv);
        sum_x = D::add(sum_x, ux[k]), sum_y = D::add(sum_y, uy[k]), sum_z = D::add(sum_z, uz[k]);
        farthest = lane_max(farthest, d);
        bad = D::either(bad, D::inverse(D::both(D::gt(d, zero), D::lt(d, D::set(1e300)))));
    }
    const F len = D::sqrt(D::add(D::add(D::mul(sum_x, sum_x), D::mul(sum_y, sum_y)), D::mul(sum_z, sum_z)));
    const F inv = D::div(one, len);
    const F axis_x = D::mul(sum_x, inv), axis_y = D::mul(sum_y, inv), axis_z = D::mul(sum_z, inv);
    bad = D::either(bad, D::inverse(D::gt(len, D::set(1e-12))));
    // The widest direction is the one of least cosine.
    F least = one;
    for (int k = 0; k < g.n; ++k)
        least = lane_min(least, D::add(D::add(D::mul(axis_x, ux[k]), D::mul(axis_y, uy[k])), D::mul(axis_z, uz[k])));
    // The nearest any point of the hull comes to the light (the hull lies in the ball around its
    // centroid), less what float32 may add.
    const F ex = D::sub(ox, D::set(g.cx)), ey = D::sub(oy, D::set(g.cy)), ez = D::sub(oz, D::set(g.cz));
    const F error = D::add(D::set(g.position_error), D::load(in.position_error.data() + first));
    const F centre = D::sqrt(D::add(D::add(D::mul(ex, ex), D::mul(ey, ey)), D::mul(ez, ez)));
    const F nearest = lane_max(zero, D::sub(centre, D::set(g.spread)));
    const F d_min = g.placed ? lane_max(zero, D::sub(nearest, error)) : zero;
    const F d_max = g.placed ? D::add(farthest, error) : D::set(1e300);
    // The angle by which float32 may turn a direction (direction_pad; 0.5 and more: no cone),
    // widened as pad_angle does.
    const F pad = D::select(D::gt(d_min, zero), D::add(D::set(angle_slack), D::div(error, d_min)), one);
    const F pad3 = D::mul(D::mul(pad, pad), pad), pad5 = D::mul(D::mul(pad3, pad), pad);
    const F taylor = D::add(D::sub(pad, D::div(pad3, D::set(6.0))), D::div(pad5, D::set(120.0)));
    const F pad_sin = D::select(D::lt(pad, D::set(0.01)), pad, taylor);
    const F pad_cos = D::sqrt(lane_max(zero, D::sub(one, D::mul(pad_sin, pad_sin))));
    const F c = lane_min(least, one), s = D::sqrt(lane_max(zero, D::sub(one, D::mul(c, c))));
    const F cr = D::sub(D::mul(c, pad_cos), D::mul(s, pad_sin)), sr = D::add(D::mul(s, pad_cos), D::mul(c, pad_sin));
    bad = D::either(bad, D::inverse(D::lt(pad, D::set(0.5))));
    bad = D::either(bad, D::inverse(D::gt(least, D::set(1e-6))));
    bad = D::either(bad, D::inverse(below_pi(cr, sr)));
    const M sun = D::gt(D::load(in.sun.data() + first), zero);
    const M l_all = D::both(D::inverse(sun), D::either(D::all(!g.placed), bad));
    const F lx = D::select(sun, D::load(in.sun_x.data() + first), axis_x);
    const F ly = D::select(sun, D::load(in.sun_y.data() + first), axis_y);
    const F lz = D::select(sun, D::load(in.sun_z.data() + first), axis_z);
    const F lc = D::select(sun, one, cr), ls = D::select(sun, zero, sr);
    // The attenuation's denominator grows with distance (its coefficients are non-negative).
    const F k0 = D::load(in.k0.data() + first), k1 = D::load(in.k1.data() + first), k2 = D::load(in.k2.data() + first);
    const F far_denominator = D::add(D::add(k0, D::mul(k1, d_max)), D::mul(D::mul(k2, d_max), d_max));
    const F near_denominator = D::add(D::add(k0, D::mul(k1, d_min)), D::mul(D::mul(k2, d_min), d_min));
    const F tiny = D::set(1e-30);
    D::store(out.att_lo + lane, D::select(sun, one, D::mul(D::div(one, lane_max(far_denominator, tiny)), D::set(1.0 - relative_slack))));
    D::store(out.att_hi + lane, D::select(sun, one, D::mul(D::div(one, lane_max(near_denominator, tiny)), D::set(1.0 + relative_slack))));
    // The spot cosine: -L against the spot's (exact) axis; only blocks with a spot light read it.
    if (in.block_has_cone[std::size_t(first / LightRanges::block)]) {
        const F minus = D::set(-1.0);
        const F sx = D::load(in.spot_x.data() + first), sy = D::load(in.spot_y.data() + first), sz = D::load(in.spot_z.data() + first);
        cos_range(sx, sy, sz, one, zero, D::all(false), D::mul(lx, minus), D::mul(ly, minus), D::mul(lz, minus), lc, ls,
                  l_all, out.spot_lo + lane, out.spot_hi + lane);
        // And from the points: -L is the normalised sum of a positive blend of the -u_k, so the
        // cosine lies among -u_k.axis, scaled by the blend's least length, give or take L's float
        // error. The narrower range holds.
        F lo = D::set(2.0), hi = D::set(-2.0);
        for (int k = 0; k < g.n; ++k) {
            const F c = D::sub(zero, D::add(D::add(D::mul(ux[k], sx), D::mul(uy[k], sy)), D::mul(uz[k], sz)));
            lo = lane_min(lo, c), hi = lane_max(hi, c);
        }
        narrow_to_blend(lo, hi, D::sub(least, D::set(1e-12)), D::add(pad, D::set(cosine_slack)),
                        D::inverse(D::either(sun, l_all)), out.spot_lo + lane, out.spot_hi + lane);
    }
    cos_range(g.N, lx, ly, lz, lc, ls, l_all, out.nl_lo + lane, out.nl_hi + lane);
    cos_range(g.M, lx, ly, lz, lc, ls, l_all, out.ml_lo + lane, out.ml_hi + lane);
    // N.L once more, from pairs of points: at any point of the hull, N is the normalised sum of a
    // positive blend of the points' unit normals n_j, and L that of one of their unit directions
    // u_k (to a point light, weighted by distance; a sun's is fixed), so its unnormalised dot lies
    // among the n_j.u_k and each sum's length between the least cosine to its axis and 1. Much
    // tighter than two cones, whose disks hold far more than the points' polygon. Widened by the
    // float error of N (angle_slack), of L (pad) and of the dot product; the narrower of the two
    // ranges holds.
    if (g.pairs) {
        F lo = D::set(2.0), hi = D::set(-2.0);
        const F sx = D::load(in.sun_x.data() + first), sy = D::load(in.sun_y.data() + first), sz = D::load(in.sun_z.data() + first);
        F normal_light[HullGeometry::quadrupled][HullGeometry::quadrupled];  // [j][k]: n_j.u_k, for the quadruples
        for (int k = 0; k < g.n; ++k) {
            const F vx = D::select(sun, sx, ux[k]), vy = D::select(sun, sy, uy[k]), vz = D::select(sun, sz, uz[k]);
            ux[k] = vx, uy[k] = vy, uz[k] = vz;
            for (int j = 0; j < g.n; ++j) {
                const F d = D::add(D::add(D::mul(D::set(g.nx[j]), vx), D::mul(D::set(g.ny[j]), vy)), D::mul(D::set(g.nz[j]), vz));
                if (g.quadruples) normal_light[j][k] = d;
                lo = lane_min(lo, d), hi = lane_max(hi, d);
            }
        }
        const F light_least = D::select(sun, one, D::sub(least, D::set(1e-12)));
        const M usable = D::inverse(l_all);
        narrow_to_blend(lo, hi, D::mul(D::set(g.normal_least), light_least),
                        D::add(D::add(D::set(angle_slack), D::select(sun, zero, pad)), D::set(cosine_slack)), usable,
                        out.nl_lo + lane, out.nl_hi + lane);
        // M.L = 2 (N.V)(N.L) - V.L, N, V and L the normalised sums of positive blends n, v and l of
        // the n_j, the unit view vectors v_a and the u_b. With W = a_j a_k b_a c_b the blends'
        // weights over quadruples (j, k, a, b) (they sum to 1): 2 (n.v)(n.l) = sum W s, where
        // s = (n_j.v_a)(n_k.u_b) + (n_k.v_a)(n_j.u_b), |n|^2 = sum W G with G = n_j.n_k, and
        // v.l = sum W v_a.u_b. So M.L |v| |l| = sum W s / sum W G - sum W v_a.u_b, and the first
        // ratio is a blend of s / G with weights W G / sum W G, which differ from W by at most
        // a share (1 / least G - 1) = normal_spread: M.L |v| |l| lies among s / G - v_a.u_b, give or
        // take normal_spread times half the spread of v_a.u_b. Then |v| |l| lies in
        // [view_least light_least, 1]. Near a highlight's peak this is off only to second order,
        // where cones are off to first. Widened by M's float error (twice N's and once V's: M
        // reflects V about N) and L's.
        if (g.quadruples && g.specular) {
            F m_lo = D::set(1e300), m_hi = D::set(-1e300), vl_lo = D::set(1e300), vl_hi = D::set(-1e300);
            for (int a = 0; a < g.n; ++a)
                for (int b = 0; b < g.n; ++b) {
                    const F view_light = D::add(D::add(D::mul(D::set(g.vx[a]), ux[b]), D::mul(D::set(g.vy[a]), uy[b])),
                                                D::mul(D::set(g.vz[a]), uz[b]));
                    vl_lo = lane_min(vl_lo, view_light), vl_hi = lane_max(vl_hi, view_light);
                    for (int j = 0; j < g.n; ++j)
                        for (int k = j; k < g.n; ++k) {
                            const F s = D::add(D::mul(D::set(g.normal_view[j][a]), normal_light[k][b]),
                                               D::mul(D::set(g.normal_view[k][a]), normal_light[j][b]));
                            const F term = D::sub(D::mul(s, D::set(g.normal_inverse[j][k])), view_light);
                            m_lo = lane_min(m_lo, term), m_hi = lane_max(m_hi, term);
                        }
                }
            const F reweighted = D::mul(D::set(0.5 * g.normal_spread), D::sub(vl_hi, vl_lo));
            m_lo = D::sub(m_lo, reweighted), m_hi = D::add(m_hi, reweighted);
            narrow_to_blend(m_lo, m_hi, D::mul(D::set(g.view_least), light_least),
                            D::add(D::add(D::set(2.0 * angle_slack + g.view_pad), D::select(sun, zero, pad)), D::set(cosine_slack)),
                            usable, out.ml_lo + lane, out.ml_hi + lane);
        }
    }
}

// x[k]^y[k] into out[k] for k in [0, count), D::width at a time (the tail padded with 1^1).
LANES_TARGET void powers_lanes(const double* x, const double* y, int count, double* out) {
    for (int k = 0; k < count; k += D::width) {
        double xs[D::width], ys[D::width], result[D::width];
        for (int j = 0; j < D::width; ++j) xs[j] = k + j < count ? x[k + j] : 1.0, ys[j] = k + j < count ? y[k + j] : 1.0;
        D::store(result, power_lanes(D::load(xs), D::load(ys)));
        for (int j = 0; j < D::width && k + j < count; ++j) out[k + j] = result[j];
    }
}
