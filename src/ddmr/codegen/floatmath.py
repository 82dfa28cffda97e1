"""The float build's own elementary functions, so that it computes the same bits on every
target.

newlib's float libm (the Cortex-M4F's) and glibc's (the host's) round ``expf``, ``logf``,
``powf``, ``sinf``, ``cosf``, ``atanf`` and ``atan2f`` differently in the last bit for a few
per cent of arguments (docs/codegen.md has the measurement), and which libm a user's host has
changes the bits again (glibc 2.41 made several of them correctly rounded). The float library
therefore carries these functions itself as ``static`` C (``ddmr_expf`` …), written with
IEEE ``+ - * /`` and comparisons only, plus ``<math.h>``'s exact operations (``fabsf``,
``copysignf``, ``signbit``): both targets round those identically, and gcc's ``-std=c99``
contracts no ``a*b + c`` into a fused multiply-add (``-ffp-contract=off``; the target's
``vmla.f32`` is the unfused multiply-then-add). The algorithms and coefficients are Cephes'
single-precision ones (S. L. Moshier), about 1 to 2 ulp from the correctly rounded result.

The double build keeps libm: its step is held to the Python run to 1e-12, and both libms'
double functions agree with the simulator's there.
"""

from __future__ import annotations

import re

__all__ = ["OWN", "definitions"]

# libm's name (without f) -> C of the static function ddmr_<name>f
_SOURCES = {
    "bits": """\
static uint32_t ddmr_bits(float x)
{
    union { float f; uint32_t u; } v;
    v.f = x;
    return v.u;
}
""",
    "from_bits": """\
static float ddmr_from_bits(uint32_t u)
{
    union { float f; uint32_t u; } v;
    v.u = u;
    return v.f;
}
""",
    "exp": """\
/* e^x: x = n ln2 + r, |r| <= ln2/2 (Cody-Waite), a degree-6 polynomial, times 2^n. */
static float ddmr_expf(float x)
{
    float n, r, p;
    int32_t k, k1;
    if (x != x) return x + x;
    if (x > 88.72283905f) return INFINITY;
    if (x < -87.33654475f) return 0.0f;
    n = (x * 1.44269504088896341f + 12582912.0f) - 12582912.0f; /* nearest integer */
    r = (x - n * 0.693359375f) - n * (-2.12194440e-4f);
    p = 1.9875691500e-4f;
    p = p * r + 1.3981999507e-3f;
    p = p * r + 8.3334519073e-3f;
    p = p * r + 4.1665795894e-2f;
    p = p * r + 1.6666665459e-1f;
    p = p * r + 5.0000001201e-1f;
    p = (p * (r * r) + r) + 1.0f;
    k = (int32_t)n;
    k1 = k / 2; /* 2^n as two factors, each a normal float */
    return (p * ddmr_from_bits((uint32_t)(k1 + 127) << 23))
        * ddmr_from_bits((uint32_t)(k - k1 + 127) << 23);
}
""",
    "log": """\
/* ln x of a positive finite x as big + small: x = m 2^e with sqrt(1/2) <= m < sqrt(2),
   big = e ln2's first 9 bits (exact), small the rest: a degree-9 polynomial in m - 1. */
static void ddmr_log_parts(float x, float *big, float *small)
{
    uint32_t u;
    int32_t e;
    float m, z, y, fe;
    e = 0;
    if (x < 1.17549435e-38f) { x *= 8388608.0f; e = -23; } /* subnormal */
    u = ddmr_bits(x);
    e += (int32_t)((u >> 23) & 0xffu) - 126;
    m = ddmr_from_bits((u & 0x007fffffu) | 0x3f000000u); /* in [0.5, 1) */
    if (m < 0.707106781186547524f) { e -= 1; m = (m + m) - 1.0f; } else { m = m - 1.0f; }
    z = m * m;
    y = 7.0376836292e-2f;
    y = y * m - 1.1514610310e-1f;
    y = y * m + 1.1676998740e-1f;
    y = y * m - 1.2420140846e-1f;
    y = y * m + 1.4249322787e-1f;
    y = y * m - 1.6668057665e-1f;
    y = y * m + 2.0000714765e-1f;
    y = y * m - 2.4999993993e-1f;
    y = y * m + 3.3333331174e-1f;
    y = (y * m) * z;
    fe = (float)e;
    y = y + fe * (-2.12194440e-4f);
    y = y - 0.5f * z;
    *small = m + y;
    *big = fe * 0.693359375f;
}

/* ln x */
static float ddmr_logf(float x)
{
    float big, small;
    if (x != x || x == INFINITY) return x + x;
    if (x < 0.0f) return NAN;
    if (x == 0.0f) return -INFINITY;
    ddmr_log_parts(x, &big, &small);
    return small + big;
}
""",
    "pow": """\
/* x^y = e^(y ln x), with y ln x to about twice float's precision: y times ln x's exact big
   part as an exact product (Dekker's, no fused multiply-add), plus y times its small part;
   a negative x only with an integer y. */
static float ddmr_powf(float x, float y)
{
    float a, r, h, big, small, yh, yl, bh, bl, p, q, s, err;
    if (y == 0.0f || x == 1.0f) return 1.0f;
    if (x != x || y != y) return x + y;
    a = fabsf(x);
    if (a == 0.0f) return y > 0.0f ? 0.0f : INFINITY;
    if (a == INFINITY || fabsf(y) > 1.0e6f) {
        r = ddmr_expf(y * ddmr_logf(a));
    } else {
        ddmr_log_parts(a, &big, &small);
        p = 4097.0f * y; yh = p - (p - y); yl = y - yh; /* y and big split in halves */
        p = 4097.0f * big; bh = p - (p - big); bl = big - bh;
        p = y * big;
        q = ((yh * bh - p) + yh * bl + yl * bh) + yl * bl; /* y big = p + q exactly */
        q = q + y * small;
        s = p + q;
        err = (p - s) + q; /* y ln x = s + err */
        r = ddmr_expf(s);
        if (r != INFINITY) r = r + r * err; /* e^err = 1 + err */
    }
    if (x > 0.0f || fabsf(y) >= 4194304.0f) return r; /* a large |y| counts as even */
    h = (y * 0.5f + 12582912.0f) - 12582912.0f; /* nearest integer to y/2 */
    if ((y + 12582912.0f) - 12582912.0f != y) return NAN; /* not an integer */
    return (h + h == y) ? r : -r; /* an odd exponent keeps the sign of x */
}
""",
    "sincos": """\
/* sin or cos of x, |x| < 2^32 (accurate to |x| ~ 8192): x = j pi/4 + r by a three-part
   Cody-Waite reduction, then the octant's sine or cosine polynomial. */
static float ddmr_sincos(float x, int cosine)
{
    float a, y, r, z, p;
    uint32_t j;
    int negative;
    if (x != x || fabsf(x) == INFINITY || fabsf(x) >= 4.0e9f) return x - x;
    negative = !cosine && x < 0.0f;
    a = fabsf(x);
    j = (uint32_t)(a * 1.27323954473516f); /* 4/pi */
    y = (float)j;
    if (j & 1u) { j += 1u; y += 1.0f; }
    j &= 7u;
    if (j > 3u) { negative = !negative; j -= 4u; }
    if (cosine && j > 1u) negative = !negative;
    r = ((a - y * 0.78515625f) - y * 2.4187564849853515625e-4f) - y * 3.77489497744594108e-8f;
    z = r * r;
    if ((j == 1u || j == 2u) == (cosine != 0)) { /* the sine polynomial */
        p = ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
    } else {
        p = ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z
             + 4.166664568298827e-2f) * z * z - 0.5f * z + 1.0f;
    }
    return negative ? -p : p;
}
""",
    "sin": """\
static float ddmr_sinf(float x)
{
    return ddmr_sincos(x, 0);
}
""",
    "cos": """\
static float ddmr_cosf(float x)
{
    return ddmr_sincos(x, 1);
}
""",
    "tanh": """\
/* tanh x: an odd polynomial below 0.625, 1 - 2/(e^2|x| + 1) above. */
static float ddmr_tanhf(float x)
{
    float a = fabsf(x), z;
    if (x != x) return x + x;
    if (a > 44.0148459f) return copysignf(1.0f, x);
    if (a >= 0.625f) {
        z = 1.0f - 2.0f / (ddmr_expf(a + a) + 1.0f);
        return x < 0.0f ? -z : z;
    }
    if (x == 0.0f) return x;
    z = x * x;
    return ((((-5.70498872745e-3f * z + 2.06390887954e-2f) * z - 5.37397155531e-2f) * z
             + 1.33314422036e-1f) * z - 3.33332819422e-1f) * z * x + x;
}
""",
    "atan": """\
/* arctan x: reduced to |t| <= tan(pi/8) by pi/2 - arctan(1/x) or pi/4 + arctan((x-1)/(x+1)). */
static float ddmr_atanf(float x)
{
    float a = fabsf(x), base = 0.0f, t, z, y;
    if (x != x) return x + x;
    if (x == 0.0f) return x;
    t = a;
    if (a > 2.414213562373095f) { base = 1.5707963267948966f; t = -1.0f / a; }
    else if (a > 0.4142135623730950f) { base = 0.7853981633974483f; t = (a - 1.0f) / (a + 1.0f); }
    z = t * t;
    y = base + ((((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z
                 - 3.33329491539e-1f) * z * t + t);
    return x < 0.0f ? -y : y;
}
""",
    "atan2": """\
/* The angle of (x, y), in (-pi, pi], with C's signs of zero. */
static float ddmr_atan2f(float y, float x)
{
    float w;
    if (x != x || y != y) return x + y;
    if (y == 0.0f) return (x < 0.0f || (x == 0.0f && signbit(x))) ? copysignf(3.14159265358979f, y) : y;
    if (x == 0.0f) return copysignf(1.5707963267948966f, y);
    w = ddmr_atanf(y / x);
    if (x > 0.0f) return w;
    return y < 0.0f ? w - 3.14159265358979f : w + 3.14159265358979f;
}
""",
}

# the functions with a ddmr_ version, and what each one's C calls
OWN = ("exp", "log", "pow", "sin", "cos", "tanh", "atan", "atan2")
_NEEDS = {"exp": ("from_bits",), "log": ("bits", "from_bits"), "from_bits": (), "pow": ("exp", "log"), "sin": ("sincos",),
          "cos": ("sincos",), "tanh": ("exp",), "atan": (), "atan2": ("atan",), "sincos": (),
          "bits": ()}
_ORDER = ("bits", "from_bits", "exp", "log", "pow", "sincos", "sin", "cos", "tanh", "atan", "atan2")


def definitions(code: str) -> str:
    """The C of the ddmr_ functions ``code`` calls (and those they call), in dependency
    order; empty when it calls none."""
    wanted: set[str] = set()
    todo = [name for name in OWN if re.search(rf"\bddmr_{name}f\(", code)]
    while todo:
        name = todo.pop()
        if name not in wanted:
            wanted.add(name)
            todo += _NEEDS[name]
    return "\n".join(_SOURCES[name] for name in _ORDER if name in wanted)
