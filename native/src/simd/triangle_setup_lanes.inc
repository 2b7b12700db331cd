// The per-triangle setup (scene.cpp) for D::width triangles at a time, written once against a lane
// type `D` and included once per instruction set (double_lanes_per_set.inc). Every operation is the
// scalar setup's, in its order, one IEEE operation a lane: every set gives its bits. Negation is a
// product with -1, which keeps the sign of zero as unary minus does.

// Row i of m applied to the point (x, y, z): transform_point's sum, in its order.
LANES_TARGET D::F matrix_row(const Mat4& m, int i, D::F x, D::F y, D::F z) {
    return D::add(D::add(D::add(D::mul(D::set(m.m[i][0]), x), D::mul(D::set(m.m[i][1]), y)), D::mul(D::set(m.m[i][2]), z)),
                  D::set(m.m[i][3]));
}
// p1 q1 - p2 q2.
LANES_TARGET D::F cross_term(D::F p1, D::F q1, D::F p2, D::F q2) { return D::sub(D::mul(p1, q1), D::mul(p2, q2)); }

// Triangles [first, first + count) of `corners` (nine floats each), count <= D::width, into out[0, count):
// the face normal, and the barycentric and depth planes with their flags (setup_barycentric_planes).
LANES_TARGET void setup_triangles_lanes(const float* corners, std::size_t first, int count, const Camera& cam,
                                        Triangle* out) {
    using F = D::F;
    using M = D::M;
    // Lane j holds triangle first + j; lanes past `count` repeat the first one (read, never stored).
    double p[9][D::width];
    for (int j = 0; j < D::width; ++j) {
        const float* c = corners + 9 * (first + std::size_t(j < count ? j : 0));
        for (int v = 0; v < 9; ++v) p[v][j] = c[v];
    }
    F x[3], y[3], z[3];
    for (int k = 0; k < 3; ++k) x[k] = D::load(p[3 * k]), y[k] = D::load(p[3 * k + 1]), z[k] = D::load(p[3 * k + 2]);
    const F zero = D::set(0.0), minus = D::set(-1.0);

    // The face normal: the double cross product of the edges, normalised (zero where degenerate).
    const F e1x = D::sub(x[1], x[0]), e1y = D::sub(y[1], y[0]), e1z = D::sub(z[1], z[0]);
    const F e2x = D::sub(x[2], x[0]), e2y = D::sub(y[2], y[0]), e2z = D::sub(z[2], z[0]);
    const F fx = D::sub(D::mul(e1y, e2z), D::mul(e1z, e2y));
    const F fy = D::sub(D::mul(e1z, e2x), D::mul(e1x, e2z));
    const F fz = D::sub(D::mul(e1x, e2y), D::mul(e1y, e2x));
    const F fl = D::sqrt(D::add(D::add(D::mul(fx, fx), D::mul(fy, fy)), D::mul(fz, fz)));
    const M some = D::gt(fl, zero);
    double face[3][D::width];
    D::store(face[0], D::select(some, D::div(fx, fl), zero));
    D::store(face[1], D::select(some, D::div(fy, fl), zero));
    D::store(face[2], D::select(some, D::div(fz, fl), zero));

    // Clip-space x, y and w of the corners, and their depths (camera-space distance along -Z).
    F clip_x[3], clip_y[3], clip_w[3], depth[3];
    for (int k = 0; k < 3; ++k) {
        clip_x[k] = matrix_row(cam.world_to_clip, 0, x[k], y[k], z[k]);
        clip_y[k] = matrix_row(cam.world_to_clip, 1, x[k], y[k], z[k]);
        clip_w[k] = matrix_row(cam.world_to_clip, 3, x[k], y[k], z[k]);
        depth[k] = D::mul(minus, matrix_row(cam.world_to_camera, 2, x[k], y[k], z[k]));
    }
    const F a = clip_x[0], b = clip_x[1], c = clip_x[2];
    const F d = clip_y[0], e = clip_y[1], f = clip_y[2];
    const F g = clip_w[0], h = clip_w[1], i = clip_w[2];
    const F cof[3][3] = {
        {cross_term(e, i, f, h), D::mul(minus, cross_term(b, i, c, h)), cross_term(b, f, c, e)},
        {D::mul(minus, cross_term(d, i, f, g)), cross_term(a, i, c, g), D::mul(minus, cross_term(a, f, c, d))},
        {cross_term(d, h, e, g), D::mul(minus, cross_term(a, h, b, g)), cross_term(a, e, b, d)},
    };
    const F det = D::add(D::add(D::mul(a, cof[0][0]), D::mul(b, cof[1][0])), D::mul(c, cof[2][0]));
    // Finite and non-zero (det - det is 0 only for a finite det).
    const M projectable = D::both(D::eq(D::sub(det, det), zero), D::inverse(D::eq(det, zero)));
    const M clockwise = D::lt(det, zero);
    const F sx = D::set(2.0 / cam.width), sy = D::set(-2.0 / cam.height);
    F bary[3][3];
    for (int k = 0; k < 3; ++k) {
        const F r0 = D::div(cof[k][0], det), r1 = D::div(cof[k][1], det), r2 = D::div(cof[k][2], det);
        bary[k][0] = D::select(projectable, D::mul(r0, sx), zero);
        bary[k][1] = D::select(projectable, D::mul(r1, sy), zero);
        bary[k][2] = D::select(projectable, D::add(D::sub(r2, r0), r1), zero);
    }
    double planes[12][D::width];
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j) D::store(planes[3 * k + j], bary[k][j]);
    for (int j = 0; j < 3; ++j)
        D::store(planes[9 + j], D::select(projectable, D::add(D::add(D::mul(bary[0][j], depth[0]), D::mul(bary[1][j], depth[1])),
                                                              D::mul(bary[2][j], depth[2])),
                                          zero));
    double flags[2][D::width];
    D::store(flags[0], D::select(projectable, D::set(1.0), zero));
    D::store(flags[1], D::select(clockwise, D::set(1.0), zero));
    for (int j = 0; j < count; ++j) {
        Triangle& tri = out[j];
        tri.face_normal = {float(face[0][j]), float(face[1][j]), float(face[2][j])};
        tri.projectable = flags[0][j] != 0.0;
        tri.clockwise_on_screen = flags[1][j] != 0.0;
        for (int k = 0; k < 3; ++k)
            for (int m = 0; m < 3; ++m) tri.bary[k][m] = planes[3 * k + m][j];
        for (int m = 0; m < 3; ++m) tri.depth_numerator[m] = planes[9 + m][j];
    }
}
