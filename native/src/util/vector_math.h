// Small vector and matrix types shared by every stage of the pipeline.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace adaptive {

struct Vec3 {
    float x = 0.f, y = 0.f, z = 0.f;

    constexpr Vec3() = default;
    constexpr Vec3(float x_, float y_, float z_) : x(x_), y(y_), z(z_) {}

    float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
    Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
    Vec3 operator-() const { return {-x, -y, -z}; }
    Vec3 operator*(float s) const { return {x * s, y * s, z * s}; }
    Vec3& operator+=(const Vec3& o) {
        x += o.x;
        y += o.y;
        z += o.z;
        return *this;
    }
};

inline Vec3 operator*(float s, const Vec3& v) { return v * s; }
// Per-channel product: colours multiply channel by channel (SPEC 3).
inline Vec3 mul(const Vec3& a, const Vec3& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline float dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float length(const Vec3& v) { return std::sqrt(dot(v, v)); }
inline float max_component(const Vec3& v) { return std::fmax(v.x, std::fmax(v.y, v.z)); }
inline Vec3 abs(const Vec3& v) { return {std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)}; }
// Per-channel minimum and maximum.
inline Vec3 min(const Vec3& a, const Vec3& b) { return {std::fmin(a.x, b.x), std::fmin(a.y, b.y), std::fmin(a.z, b.z)}; }
inline Vec3 max(const Vec3& a, const Vec3& b) { return {std::fmax(a.x, b.x), std::fmax(a.y, b.y), std::fmax(a.z, b.z)}; }

// Largest per-channel absolute difference: the sample difference of SPEC 4.
inline float max_abs_difference(const Vec3& a, const Vec3& b) { return max_component(abs(a - b)); }

// Normalises v; a zero-length (or non-finite) v yields `fallback` instead of NaNs.
inline Vec3 normalize_or(const Vec3& v, const Vec3& fallback) {
    const float len = length(v);
    if (!(len > 0.f) || !std::isfinite(len)) return fallback;
    return v * (1.f / len);
}

// v's length in double: finite and exact enough for any finite float vector, where float's
// squares overflow past about 1.8e19 and underflow below 1e-19.
inline double length_in_double(const Vec3& v) {
    const double x = v.x, y = v.y, z = v.z;
    return std::sqrt(x * x + y * y + z * z);
}

// normalize_or for a direction given at any finite scale: in float where its squared length lies in
// float's normal range (the same bits as normalize_or), else in double.
inline Vec3 unit_direction_or(const Vec3& v, const Vec3& fallback) {
    const float squared = dot(v, v);
    if (squared >= 1.17549435e-38f && squared <= 3.40282347e38f) return normalize_or(v, fallback);
    const double len = length_in_double(v);
    if (!(len > 0.0)) return fallback;
    return {float(v.x / len), float(v.y / len), float(v.z / len)};
}

// Clamps to [0, 1]; NaN maps to 0 so that no NaN reaches an image.
inline float saturate(float v) { return v > 0.f ? (v < 1.f ? v : 1.f) : 0.f; }
inline Vec3 saturate(const Vec3& v) { return {saturate(v.x), saturate(v.y), saturate(v.z)}; }
// Clamps a non-negative colour to at most 1 per channel; inf maps to 1.
inline Vec3 at_most_one(const Vec3& v) { return {std::fmin(v.x, 1.f), std::fmin(v.y, 1.f), std::fmin(v.z, 1.f)}; }

// Double precision, for geometry whose bounds must not lose their margins to float rounding
// (face normals, local light analysis, certification).
struct Vec3d {
    double x = 0.0, y = 0.0, z = 0.0;

    Vec3d operator+(const Vec3d& o) const { return {x + o.x, y + o.y, z + o.z}; }
    Vec3d operator-(const Vec3d& o) const { return {x - o.x, y - o.y, z - o.z}; }
    Vec3d operator-() const { return {-x, -y, -z}; }
    Vec3d operator*(double s) const { return {x * s, y * s, z * s}; }
};

inline Vec3d widen(const Vec3& v) { return {v.x, v.y, v.z}; }
inline double dot(const Vec3d& a, const Vec3d& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3d cross(const Vec3d& a, const Vec3d& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(const Vec3d& v) { return std::sqrt(dot(v, v)); }
inline double max_abs_coordinate(const Vec3d& v) { return std::fmax(std::fabs(v.x), std::fmax(std::fabs(v.y), std::fabs(v.z))); }

// An angle in [0, pi] as its cosine and sine: bounding cones are widened, summed and compared by
// angle-sum identities, with no arc cosine or arc sine per cone (local light analysis,
// certification).
struct Angle {
    double c = 1.0, s = 0.0;

    static Angle radians(double a) { return {std::cos(a), std::sin(a)}; }
    static Angle from_cos(double c) {
        c = std::clamp(c, -1.0, 1.0);
        return {c, std::sqrt(std::max(0.0, 1.0 - c * c))};
    }
    static Angle between(const Vec3d& unit_a, const Vec3d& unit_b) { return from_cos(dot(unit_a, unit_b)); }
    Angle twice() const { return {2.0 * c * c - 1.0, 2.0 * s * c}; }  // for angles below pi/2
};

// a + b; false where the sum reaches pi (then it bounds nothing).
inline bool add_angles(const Angle& a, const Angle& b, Angle& sum) {
    sum = {a.c * b.c - a.s * b.s, a.s * b.c + a.c * b.s};
    return sum.s > 0.0 || (sum.s == 0.0 && sum.c > 0.0);
}
// theta > a, for an angle theta in [0, pi] and a below pi.
inline bool exceeds(const Angle& theta, const Angle& a) { return theta.c < a.c; }

// Row-major 4x4 matrix acting on column vectors (SPEC 2).
struct Mat4 {
    double m[4][4] = {};

    static Mat4 identity() {
        Mat4 r;
        for (int i = 0; i < 4; ++i) r.m[i][i] = 1.0;
        return r;
    }
    Mat4 operator*(const Mat4& o) const {
        Mat4 r;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                double s = 0.0;
                for (int k = 0; k < 4; ++k) s += m[i][k] * o.m[k][j];
                r.m[i][j] = s;
            }
        return r;
    }
    // m * [x, y, z, 1], all four components.
    void transform_point(const Vec3d& p, double out[4]) const {
        for (int i = 0; i < 4; ++i) out[i] = m[i][0] * p.x + m[i][1] * p.y + m[i][2] * p.z + m[i][3];
    }
};

// Inverse of a general 4x4 matrix by cofactors; returns false when it is singular.
bool invert(const Mat4& a, Mat4& inverse);

}  // namespace adaptive
