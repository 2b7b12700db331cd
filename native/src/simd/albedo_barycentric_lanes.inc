// shaded_barycentrics at pixels (x0 + i, row) for i in [0, n) (n a multiple of D::width) into b[k][i],
// one pixel a lane, in double as shaded_barycentrics (not yet rounded to float). Compiled once per lane
// type by double_lanes_per_set.inc (texturing.cpp).
LANES_TARGET void albedo_barycentrics_lanes(const Triangle& tri, int x0, int row, int n, double* const b[3]) {
    const D::F zero = D::set(0.0), one = D::set(1.0), py = D::set(row + 0.5);
    alignas(64) double centre[D::width];
    for (int j = 0; j < D::width; ++j) centre[j] = j + 0.5;
    const D::F centres = D::load(centre);
    D::F along[3], across[3], offset[3];
    for (int k = 0; k < 3; ++k) {
        along[k] = D::set(tri.bary[k][0]);
        across[k] = D::mul(D::set(tri.bary[k][1]), py);
        offset[k] = D::set(tri.bary[k][2]);
    }
    for (int i = 0; i < n; i += D::width) {
        const D::F px = D::add(D::set(double(x0 + i)), centres);
        D::F u[3];
        for (int k = 0; k < 3; ++k) u[k] = D::add(D::add(D::mul(along[k], px), across[k]), offset[k]);
        const D::F sum = D::add(D::add(u[0], u[1]), u[2]);
        const D::F inverse = D::select(D::eq(sum, zero), zero, D::div(one, sum));
        for (D::F& v : u) {
            v = D::mul(v, inverse);
            v = D::select(D::lt(v, zero), zero, v);  // std::max(v, 0.0): NaN and -0 kept
        }
        const D::F clamped = D::add(D::add(u[0], u[1]), u[2]);
        const D::F clamped_inverse = D::select(D::gt(clamped, zero), D::div(one, clamped), zero);
        for (int k = 0; k < 3; ++k) D::store(b[k] + i, D::mul(u[k], clamped_inverse));
    }
}
