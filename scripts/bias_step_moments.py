"""Derives the exact one-step moments of a correlated bias (crates/sins-core/src/bias_step.rs) and
checks them against direct numerical integration.

A bias b' = -b/T + w (w white, PSD q) over a step [0, h], x = h/T, in step units s = t/h: the
mean m0 = int_0^1 b ds, the first Legendre moment m1 = 3 int_0^1 (2s - 1) b ds and the end value
b1 = b(1). Given b(0) = b0 each is alpha_i b0 plus a noise integral int_0^1 g_i(r) dW(r), so their
covariance is q h int_0^1 g_i g_j dr. This script prints alpha and C as combinations of
phi_k(-x) and phi_k(-2x) (the form used below x = 2) and in 1/x and e^(-x) (above), and compares
both with mpmath quadrature. Not part of the tests (it needs sympy and mpmath):
    python -m pip install sympy mpmath && python scripts/bias_step_moments.py
"""

import mpmath as mp
import sympy as sp

x, r, s = sp.symbols("x r s", positive=True)
kernels = {
    "m0": sp.integrate(sp.exp(-x * (s - r)), (s, r, 1)),
    "m1": 3 * sp.integrate((2 * s - 1) * sp.exp(-x * (s - r)), (s, r, 1)),
    "b1": sp.exp(-x * (1 - r)),
}
alpha = {
    "m0": sp.integrate(sp.exp(-x * s), (s, 0, 1)),
    "m1": 3 * sp.integrate((2 * s - 1) * sp.exp(-x * s), (s, 0, 1)),
    "b1": sp.exp(-x),
}
names = list(kernels)
covariance = {
    (a, b): sp.simplify(sp.integrate(sp.expand(kernels[a] * kernels[b]), (r, 0, 1)))
    for i, a in enumerate(names)
    for b in names[i:]
}


def phi(k: int, z: mp.mpf) -> mp.mpf:
    """phi_k(z) = sum_n z^n / (n + k)!."""
    return mp.nsum(lambda n: z**n / mp.factorial(n + k), [0, mp.inf])


# The phi forms of bias_step.rs (p_k = phi_k(-x), q_k = phi_k(-2x)).
PHI_FORMS = {
    "alpha m0": lambda p, q: p(1),
    "alpha m1": lambda p, q: 3 * p(1) - 6 * p(2),
    "alpha b1": lambda p, q: p(0),
    ("m0", "m0"): lambda p, q: -2 * p(3) + 4 * q(3),
    ("m0", "m1"): lambda p, q: 6 * p(4) + 12 * q(3) - 48 * q(4),
    ("m0", "b1"): lambda p, q: -p(2) + 2 * q(2),
    ("m1", "m1"): lambda p, q: 18 * p(3) - 36 * p(4) + 36 * q(3) - 288 * q(4) + 576 * q(5),
    ("m1", "b1"): lambda p, q: 3 * p(2) + 6 * q(2) - 24 * q(3),
    ("b1", "b1"): lambda p, q: q(1),
}

if __name__ == "__main__":
    mp.mp.dps = 30
    for key, expr in list(alpha.items()) + list(covariance.items()):
        print(key, "=", sp.simplify(expr))
    worst = 0.0
    for xv in ["1e-6", "0.01", "0.5", "1.9", "2.1", "7", "60"]:
        X = mp.mpf(xv)
        p = lambda k: phi(k, -X)  # noqa: E731
        q = lambda k: phi(k, -2 * X)  # noqa: E731
        for key, form in PHI_FORMS.items():
            if isinstance(key, tuple):
                a, b = key
                ka = sp.lambdify((x, r), kernels[a], "mpmath")
                kb = sp.lambdify((x, r), kernels[b], "mpmath")
                exact = mp.quad(lambda rr: ka(X, rr) * kb(X, rr), [0, 1 - 1 / X if X > 2 else 0.5, 1])
            else:
                exact = sp.lambdify(x, alpha[key.split()[1]], "mpmath")(X)
            worst = max(worst, float(abs(form(p, q) - exact) / max(abs(exact), mp.mpf("1e-30"))))
    print(f"phi forms against quadrature: largest relative difference {worst:.2e}")
