// Local light analysis's tests of one triangle against D::width lights at once (local_lighting.cpp),
// from light `first` into out's lanes from `lane`; written once against a lane type D
// (double_lanes.h) and included once per instruction set inside a namespace that defines D and
// LANES_TARGET. Each of D's operations is one IEEE operation per lane, so every set decides the
// same culls. The tests, in order:
// - outside the spot cone: the angle from the spot's axis to the bounding sphere's centre, less
//   the sphere's spread, exceeds the cone's half-angle plus the margin (exact: light off);
// - attenuation: the sphere's nearest point lies beyond the influence radius (tolerance: light off);
// - behind the surface: the light lies behind the plane of every corner normal placed at every
//   corner, so N.L <= 0 over the whole triangle, N(p).(light - P(p)) being a positive combination
//   of those nine terms (exact: diffuse and specular off);
// - the specular cone: every reflected eye vector M(p) and light vector L(p) stay more than the
//   cut-off angle apart, where (M.L)^s times the specular bound falls below the tolerance
//   (tolerance: specular off). Here only with the unattenuated cut-off; where that fails, the
//   cut-off of the triangle's own attenuation bound takes a power, and is left to the caller.

#include "double_power.inc"

// std::max(a, b) and std::clamp(v, lo, hi), in their order of comparisons.
LANES_TARGET D::F lane_max(D::F a, D::F b) { return D::select(D::lt(a, b), b, a); }
LANES_TARGET D::F lane_clamp(D::F v, double lo, double hi) {
    return D::select(D::lt(v, D::set(lo)), D::set(lo), D::select(D::lt(D::set(hi), v), D::set(hi), v));
}
// add_angles: the sum's cosine and sine, and where it lies below pi.
LANES_TARGET D::M add_angles_lanes(D::F ac, D::F as, D::F bc, D::F bs, D::F& c, D::F& s) {
    c = D::sub(D::mul(ac, bc), D::mul(as, bs)), s = D::add(D::mul(as, bc), D::mul(ac, bs));
    const D::F zero = D::set(0.0);
    return D::either(D::gt(s, zero), D::both(D::eq(s, zero), D::gt(c, zero)));
}
// 1 where m holds, else 0.
LANES_TARGET void store_flag(double* to, D::M m) { D::store(to, D::select(m, D::set(1.0), D::set(0.0))); }
LANES_TARGET D::F dot_lanes(D::F ax, D::F ay, D::F az, D::F bx, D::F by, D::F bz) {
    return D::add(D::add(D::mul(ax, bx), D::mul(ay, by)), D::mul(az, bz));
}

LANES_TARGET void cull_lanes(const TriangleFrame& f, const CullLights& in, const double* const material[material_fields],
                             bool shininess_positive, int first, LaneCulls& out, int lane) {
    using F = D::F;
    using M = D::M;
    const F zero = D::set(0.0), one = D::set(1.0);
    // The lights' fields, and the material's per light.
    const auto load = [](const std::vector<double>& field, int at) { return field.data() + at; };
    const F px = D::load(load(in.x, first)), py = D::load(load(in.y, first)), pz = D::load(load(in.z, first));
    const F sx = D::load(load(in.sun_x, first)), sy = D::load(load(in.sun_y, first)), sz = D::load(load(in.sun_z, first));
    const M sun = D::gt(D::load(load(in.sun, first)), zero);
    const M nz_a = D::gt(D::load(material[field_ambient] + first), zero);
    const M nz_d = D::gt(D::load(material[field_diffuse] + first), zero);
    const M nz_s = D::gt(D::load(material[field_specular] + first), zero);

    // The light seen from the triangle's bounding sphere (point and spot lights): distance,
    // direction and the sphere's angular radius.
    const F cx = D::sub(px, D::set(f.centroid.x)), cy = D::sub(py, D::set(f.centroid.y)), cz = D::sub(pz, D::set(f.centroid.z));
    const F distance = D::sqrt(dot_lanes(cx, cy, cz, cx, cy, cz));
    const F radius = D::set(f.radius);
    const M clear = D::both(D::inverse(sun), D::gt(distance, radius));
    const M unit_ok = D::both(D::gt(distance, zero), D::lt(distance, D::set(INFINITY)));
    const F inverse = D::div(one, distance);
    const F dx = D::select(unit_ok, D::mul(cx, inverse), zero), dy = D::select(unit_ok, D::mul(cy, inverse), zero),
            dz = D::select(unit_ok, D::mul(cz, inverse), zero);
    const F spread_s = lane_clamp(D::div(radius, distance), 0.0, 1.0);
    const F spread_c = D::sqrt(lane_max(zero, D::sub(one, D::mul(spread_s, spread_s))));

    // Outside the spot cone.
    F limit_c, limit_s;
    const M limit_ok = add_angles_lanes(D::load(load(in.cone_c, first)), D::load(load(in.cone_s, first)), spread_c, spread_s,
                                        limit_c, limit_s);
    const F minus = D::set(-1.0);
    const F ax = D::load(load(in.spot_x, first)), ay = D::load(load(in.spot_y, first)), az = D::load(load(in.spot_z, first));
    const F theta_c = lane_clamp(dot_lanes(D::mul(dx, minus), D::mul(dy, minus), D::mul(dz, minus), ax, ay, az), -1.0, 1.0);
    const M cone = D::gt(D::load(load(in.cone, first)), zero);
    const M outside = D::both(D::both(D::both(cone, clear), limit_ok), D::lt(theta_c, limit_c));

    // Off by the cone, else by attenuation beyond the influence radius.
    const M lit = D::either(D::either(nz_a, nz_d), nz_s);
    const M off_by_cone = D::both(lit, outside);
    const F nearest = D::select(sun, zero, lane_max(zero, D::sub(distance, radius)));
    const M beyond_reach = D::gt(nearest, D::load(material[field_radius] + first));
    const M off_by_distance = D::both(D::both(D::both(lit, D::inverse(off_by_cone)), D::inverse(sun)), beyond_reach);
    const M on = D::inverse(D::either(off_by_cone, off_by_distance));
    M a = D::both(nz_a, on), d = D::both(nz_d, on), s = D::both(nz_s, on);

    // Behind the plane of every corner normal at every corner (a sun: of every corner normal).
    M behind_point = D::all(f.normals_valid), behind_sun = D::all(f.normals_valid);
    const F margin_squared = D::set(plane_margin * plane_margin);
    for (int k = 0; k < 3; ++k) {
        const F nx = D::set(f.normal[k].x), ny = D::set(f.normal[k].y), nz = D::set(f.normal[k].z);
        behind_sun = D::both(behind_sun, D::lt(dot_lanes(nx, ny, nz, sx, sy, sz), D::set(-plane_margin)));
        for (int j = 0; j < 3; ++j) {
            const F tx = D::sub(px, D::set(f.corner[j].x)), ty = D::sub(py, D::set(f.corner[j].y)),
                    tz = D::sub(pz, D::set(f.corner[j].z));
            const F along = dot_lanes(nx, ny, nz, tx, ty, tz);
            const M steep = D::gt(D::mul(along, along), D::mul(margin_squared, dot_lanes(tx, ty, tz, tx, ty, tz)));
            behind_point = D::both(behind_point, D::both(D::lt(along, zero), steep));
        }
    }
    const M behind = D::both(D::either(d, s), D::either(D::both(sun, behind_sun), D::both(D::inverse(sun), behind_point)));
    d = D::both(d, D::inverse(behind)), s = D::both(s, D::inverse(behind));

    // The specular cone: the gap between the cones of M and L, tested against the unattenuated cut-off.
    const F k0 = D::load(load(in.k0, first)), k1 = D::load(load(in.k1, first)), k2 = D::load(load(in.k2, first));
    const F denominator = D::add(D::add(k0, D::mul(k1, nearest)), D::mul(D::mul(k2, nearest), nearest));
    const F attenuation = D::select(sun, one, D::div(one, lane_max(denominator, D::set(1e-30))));
    const F mv_x = D::set(f.mirrored_view.x), mv_y = D::set(f.mirrored_view.y), mv_z = D::set(f.mirrored_view.z);
    const F toward = D::select(sun, dot_lanes(mv_x, mv_y, mv_z, sx, sy, sz), dot_lanes(mv_x, mv_y, mv_z, dx, dy, dz));
    const F between_c = lane_clamp(toward, -1.0, 1.0);
    const F mirrored_c = D::set(f.mirrored_spread.c), mirrored_s = D::set(f.mirrored_spread.s);
    F point_c, point_s;
    const M point_ok = add_angles_lanes(mirrored_c, mirrored_s, spread_c, spread_s, point_c, point_s);
    const F gap_c = D::select(sun, mirrored_c, point_c), gap_s = D::select(sun, mirrored_s, point_s);
    const M bounded = D::both(D::all(f.reflection_valid), D::either(sun, D::both(clear, point_ok)));
    F cut_c, cut_s;
    const M cut_ok = add_angles_lanes(gap_c, gap_s, D::load(material[field_unattenuated_c] + first),
                                      D::load(material[field_unattenuated_s] + first), cut_c, cut_s);
    const M cut_valid = D::gt(D::load(material[field_unattenuated_valid] + first), zero);
    const M unattenuated = D::both(D::both(D::le(attenuation, one), cut_valid), D::both(cut_ok, D::lt(between_c, cut_c)));
    const M tested = D::both(D::both(s, D::all(shininess_positive)), bounded);
    const M specular_off = D::both(tested, unattenuated);

    store_flag(out.ambient + lane, a), store_flag(out.diffuse + lane, d);
    store_flag(out.specular + lane, D::both(s, D::inverse(specular_off)));
    store_flag(out.off_by_cone + lane, off_by_cone), store_flag(out.off_by_distance + lane, off_by_distance);
    store_flag(out.behind + lane, behind), store_flag(out.specular_off + lane, specular_off);
    store_flag(out.needs_cutoff + lane, D::both(tested, D::inverse(unattenuated)));
    store_flag(out.may_meet + lane, D::either(D::inverse(bounded), D::inverse(D::lt(between_c, gap_c))));
    D::store(out.specular_bound + lane, D::mul(D::load(material[field_specular_bound] + first), attenuation));
    D::store(out.between_c + lane, between_c), D::store(out.gap_c + lane, gap_c), D::store(out.gap_s + lane, gap_s);
}
