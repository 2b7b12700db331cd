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

#include "simd/double_power.inc"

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
            // A shaded point position_error off the corner's plane moves N.(L - P) by as much.
            const F along = D::add(dot_lanes(nx, ny, nz, tx, ty, tz), D::set(f.position_error));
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

// unit() lane by lane: v * (1 / |v|) where |v| is positive and finite, else 0 (what an unset Vec3d
// holds); the mask says where.
LANES_TARGET D::M unit_lanes(D::F x, D::F y, D::F z, D::F& ux, D::F& uy, D::F& uz) {
    const D::F zero = D::set(0.0);
    const D::F n = D::sqrt(dot_lanes(x, y, z, x, y, z));
    const D::M ok = D::both(D::gt(n, zero), D::eq(D::sub(n, n), zero));
    const D::F inverse = D::div(D::set(1.0), n);
    ux = D::select(ok, D::mul(x, inverse), zero), uy = D::select(ok, D::mul(y, inverse), zero),
    uz = D::select(ok, D::mul(z, inverse), zero);
    return ok;
}

// The circular cone around the normalised mean of three unit directions that holds them all (below
// a right angle such a cone is convex, so it also holds every positive combination of them), where
// `use` holds; elsewhere, or where the directions' sum has no direction, the unset Cone: axis 0,
// half-angle 0, not valid. Valid: narrower than a right angle less the margin.
struct ConeLanes3 {
    D::F ax, ay, az, c, s;
    D::M valid;
};
LANES_TARGET ConeLanes3 bounding_cone_lanes(const D::F (&x)[3], const D::F (&y)[3], const D::F (&z)[3], D::M use) {
    const D::F zero = D::set(0.0), one = D::set(1.0);
    D::F sx = zero, sy = zero, sz = zero;
    for (int i = 0; i < 3; ++i) sx = D::add(sx, x[i]), sy = D::add(sy, y[i]), sz = D::add(sz, z[i]);
    ConeLanes3 cone;
    const D::M ok = D::both(use, unit_lanes(sx, sy, sz, cone.ax, cone.ay, cone.az));
    D::F least = one;  // std::min(least, d): d where d < least
    for (int i = 0; i < 3; ++i) {
        const D::F d = dot_lanes(x[i], y[i], z[i], cone.ax, cone.ay, cone.az);
        least = D::select(D::lt(d, least), d, least);
    }
    const D::F c = lane_clamp(least, -1.0, 1.0);
    const D::F s = D::sqrt(lane_max(zero, D::sub(one, D::mul(c, c))));
    cone.ax = D::select(ok, cone.ax, zero), cone.ay = D::select(ok, cone.ay, zero), cone.az = D::select(ok, cone.az, zero);
    cone.c = D::select(ok, c, one), cone.s = D::select(ok, s, zero);
    cone.valid = D::both(ok, D::gt(c, D::set(margin_angle.s)));
    return cone;
}

// The frames of triangles[0, count), count <= D::width, into out: lane j holds triangle j (lanes
// past `count` repeat the first, never stored). The bounding sphere's radius is widened by 1e-6
// (relative), then by the position error e of a shaded point; the view vectors eye - P(p) are
// positive combinations of the eye - P_k, so they stay in the corners' cone, which a shaded point
// e off the triangle widens by the angle whose sine is e / (the sphere's distance from the eye);
// M = R_N(V), and reflecting about a normal within a of the mean moves M by at most 2a, so M's
// spread is the views' half-angle plus twice the normals'.
LANES_TARGET void frames_lanes(const Triangle* const* triangles, int count, const Camera& cam, TriangleFrame* out) {
    using F = D::F;
    using M = D::M;
    const F zero = D::set(0.0), one = D::set(1.0);
    double p[18][D::width];  // corners, then normals, as doubles
    for (int j = 0; j < D::width; ++j) {
        const Triangle& tri = *triangles[j < count ? j : 0];
        for (int k = 0; k < 3; ++k) {
            p[3 * k][j] = tri.corner[k].x, p[3 * k + 1][j] = tri.corner[k].y, p[3 * k + 2][j] = tri.corner[k].z;
            p[9 + 3 * k][j] = tri.normal[k].x, p[10 + 3 * k][j] = tri.normal[k].y, p[11 + 3 * k][j] = tri.normal[k].z;
        }
    }
    F x[3], y[3], z[3];
    for (int k = 0; k < 3; ++k) x[k] = D::load(p[3 * k]), y[k] = D::load(p[3 * k + 1]), z[k] = D::load(p[3 * k + 2]);
    const F third = D::set(1.0 / 3.0);
    const F cx = D::mul(D::add(D::add(x[0], x[1]), x[2]), third), cy = D::mul(D::add(D::add(y[0], y[1]), y[2]), third),
            cz = D::mul(D::add(D::add(z[0], z[1]), z[2]), third);
    F radius = zero;
    for (int k = 0; k < 3; ++k) {
        const F dx = D::sub(x[k], cx), dy = D::sub(y[k], cy), dz = D::sub(z[k], cz);
        radius = lane_max(radius, D::sqrt(dot_lanes(dx, dy, dz, dx, dy, dz)));
    }
    F largest = zero;  // the largest coordinate of the corners, for the position error
    for (int k = 0; k < 3; ++k)
        for (const F v : {x[k], y[k], z[k]}) largest = lane_max(largest, lane_max(v, D::mul(v, D::set(-1.0))));
    const F error = D::mul(largest, D::set(shaded_position_slack));
    radius = D::add(D::mul(radius, D::set(1.0 + 1e-6)), error);
    F nx[3], ny[3], nz[3];
    M normals_valid = D::all(true);
    for (int k = 0; k < 3; ++k)
        normals_valid = D::both(normals_valid, unit_lanes(D::load(p[9 + 3 * k]), D::load(p[10 + 3 * k]), D::load(p[11 + 3 * k]),
                                                          nx[k], ny[k], nz[k]));
    const ConeLanes3 normals = bounding_cone_lanes(nx, ny, nz, normals_valid);
    ConeLanes3 views;
    if (cam.orthographic) {
        // The same for every triangle: as unit() of the view axis, half-angle 0.
        Vec3d axis;
        const bool valid = unit(widen(cam.view_axis), axis);
        views = {D::set(axis.x), D::set(axis.y), D::set(axis.z), one, zero, D::all(valid)};
    } else {
        F vx[3], vy[3], vz[3];
        M ok = D::all(true);
        const F ex = D::set(double(cam.eye.x)), ey = D::set(double(cam.eye.y)), ez = D::set(double(cam.eye.z));
        for (int k = 0; k < 3; ++k) ok = D::both(ok, unit_lanes(D::sub(ex, x[k]), D::sub(ey, y[k]), D::sub(ez, z[k]), vx[k], vy[k], vz[k]));
        views = bounding_cone_lanes(vx, vy, vz, ok);
        const F ox = D::sub(ex, cx), oy = D::sub(ey, cy), oz = D::sub(ez, cz);
        const F nearest = D::sub(D::sqrt(dot_lanes(ox, oy, oz, ox, oy, oz)), radius);
        const F pad_s = D::div(error, nearest);
        const F pad_c = D::sqrt(lane_max(zero, D::sub(one, D::mul(pad_s, pad_s))));
        F wide_c, wide_s;
        const M below_pi = add_angles_lanes(views.c, views.s, pad_c, pad_s, wide_c, wide_s);
        const M padded = D::both(D::both(D::gt(nearest, error), below_pi), D::gt(wide_c, D::set(margin_angle.s)));
        views.valid = D::both(views.valid, padded);  // else the unset cone, as bounding_cone_lanes leaves it
        views.c = D::select(views.valid, wide_c, one), views.s = D::select(views.valid, wide_s, zero);
        views.ax = D::select(views.valid, views.ax, zero), views.ay = D::select(views.valid, views.ay, zero),
        views.az = D::select(views.valid, views.az, zero);
    }
    // M = R_N(V) and its spread: twice the normals' half-angle plus the views'.
    const M reflect = D::both(D::both(normals_valid, normals.valid), views.valid);
    const F twice_d = D::mul(D::set(2.0), dot_lanes(normals.ax, normals.ay, normals.az, views.ax, views.ay, views.az));
    F mx, my, mz;
    const M mirrored = D::both(reflect, unit_lanes(D::sub(D::mul(normals.ax, twice_d), views.ax),
                                                   D::sub(D::mul(normals.ay, twice_d), views.ay),
                                                   D::sub(D::mul(normals.az, twice_d), views.az), mx, my, mz));
    const F twice_c = D::sub(D::mul(D::mul(D::set(2.0), normals.c), normals.c), one);
    const F twice_s = D::mul(D::mul(D::set(2.0), normals.s), normals.c);
    F spread_c, spread_s;
    const M below_pi = add_angles_lanes(views.c, views.s, twice_c, twice_s, spread_c, spread_s);
    const M reflection_valid = D::both(mirrored, below_pi);

    double v[33][D::width];
    D::store(v[0], cx), D::store(v[1], cy), D::store(v[2], cz), D::store(v[3], radius);
    for (int k = 0; k < 3; ++k) D::store(v[4 + 3 * k], nx[k]), D::store(v[5 + 3 * k], ny[k]), D::store(v[6 + 3 * k], nz[k]);
    D::store(v[13], normals.ax), D::store(v[14], normals.ay), D::store(v[15], normals.az), D::store(v[16], normals.c),
        D::store(v[17], normals.s);
    D::store(v[18], views.ax), D::store(v[19], views.ay), D::store(v[20], views.az), D::store(v[21], views.c),
        D::store(v[22], views.s);
    D::store(v[23], D::select(mirrored, mx, zero)), D::store(v[24], D::select(mirrored, my, zero)),
        D::store(v[25], D::select(mirrored, mz, zero));
    D::store(v[26], D::select(mirrored, spread_c, one)), D::store(v[27], D::select(mirrored, spread_s, zero));
    store_flag(v[28], normals_valid), store_flag(v[29], normals.valid), store_flag(v[30], views.valid),
        store_flag(v[31], reflection_valid);
    D::store(v[32], error);
    for (int j = 0; j < count; ++j) {
        TriangleFrame& f = out[j];
        const Triangle& tri = *triangles[j];
        for (int k = 0; k < 3; ++k) f.corner[k] = widen(tri.corner[k]);
        f.centroid = {v[0][j], v[1][j], v[2][j]}, f.radius = v[3][j], f.position_error = v[32][j];
        for (int k = 0; k < 3; ++k) f.normal[k] = {v[4 + 3 * k][j], v[5 + 3 * k][j], v[6 + 3 * k][j]};
        f.normals_valid = v[28][j] != 0.0;
        f.normals.axis = {v[13][j], v[14][j], v[15][j]}, f.normals.half = {v[16][j], v[17][j]}, f.normals.valid = v[29][j] != 0.0;
        f.views.axis = {v[18][j], v[19][j], v[20][j]}, f.views.half = {v[21][j], v[22][j]}, f.views.valid = v[30][j] != 0.0;
        f.mirrored_view = {v[23][j], v[24][j], v[25][j]}, f.mirrored_spread = {v[26][j], v[27][j]};
        f.reflection_valid = v[31][j] != 0.0;
    }
}
