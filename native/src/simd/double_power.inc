// x^y in double lanes for x and y >= 0, for bounds that no libm routine may decide (glibc's pow
// takes another path on CPUs without FMA): included inside a namespace that defines a lane type D
// (double_lanes.h) and LANES_TARGET. 1 where y == 0, else 0 where x <= 0; otherwise exp2(y log2 x),
// log2 x = e + log2 m with m in [sqrt(1/2), sqrt(2)) by the series ln m = 2 t (1 + t^2/3 + ...),
// t = (m - 1) / (m + 1), to t^14, and 2^z = 2^n e^g, g = (z - n) ln 2 in [-ln(2)/2, ln(2)/2], by its
// Taylor sum to g^12: within 4e-12 (relative) of the exact power for y up to 300 (measured against
// glibc's pow over 16 million points), far inside the certification bound's relative slack.
// Results below 2^-1022 are 0; subnormal x are scaled up first.
LANES_TARGET D::F power_lanes(D::F x, D::F y) {
    using F = D::F;
    using M = D::M;
    constexpr double log_series[] = {1.0 / 15, 1.0 / 13, 1.0 / 11, 1.0 / 9, 1.0 / 7, 1.0 / 5, 1.0 / 3, 1.0};
    constexpr double exp_series[] = {1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0, 1.0 / 362880.0, 1.0 / 40320.0,
                                     1.0 / 5040.0,      1.0 / 720.0,      1.0 / 120.0,     1.0 / 24.0,     1.0 / 6.0,
                                     1.0 / 2.0,         1.0,              1.0};
    const F zero = D::set(0.0), one = D::set(1.0);
    const M positive = D::gt(x, zero);
    const M tiny = D::both(positive, D::lt(x, D::set(2.2250738585072014e-308)));  // below DBL_MIN
    const F v = D::select(tiny, D::mul(x, D::set(18014398509481984.0)), D::select(positive, x, one));  // 2^54
    F e = D::select(tiny, D::sub(D::exponent_of(v), D::set(54.0)), D::exponent_of(v));
    F m = D::mantissa_of(v);
    const M high = D::gt(m, D::set(1.4142135623730951));
    m = D::select(high, D::mul(m, D::set(0.5)), m), e = D::select(high, D::add(e, one), e);
    const F t = D::div(D::sub(m, one), D::add(m, one)), t2 = D::mul(t, t);
    F series = D::set(log_series[0]);
    for (int k = 1; k < int(sizeof log_series / sizeof *log_series); ++k) series = D::add(D::mul(series, t2), D::set(log_series[k]));
    const F z = D::mul(y, D::add(e, D::mul(D::mul(D::mul(D::set(2.0), t), series), D::set(1.4426950408889634))));
    const F n = D::floor(D::add(z, D::set(0.5)));
    const F g = D::mul(D::sub(z, n), D::set(0.6931471805599453));
    F p = D::set(exp_series[0]);
    for (int k = 1; k < int(sizeof exp_series / sizeof *exp_series); ++k) p = D::add(D::mul(p, g), D::set(exp_series[k]));
    // 2^n only for the n that are kept: below -1022 the result is 0, above 1023 infinite.
    const M low = D::lt(z, D::set(-1022.0)), huge = D::gt(z, D::set(1023.0));
    const F scale = D::power_of_two(D::select(D::either(low, huge), zero, n));
    F result = D::select(low, zero, D::select(huge, D::set(INFINITY), D::mul(p, scale)));
    result = D::select(positive, result, zero);
    return D::select(D::eq(y, zero), one, result);
}
