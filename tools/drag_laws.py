"""The three drag closures written out from their papers (as in docs/design.md §2, docs/gas.md §8 and src/coupling/drag.cpp),
for the tools' analytic numbers: beta [kg m^-3 s^-1] at porosity eps and interstitial slip s, and the minimum
fluidization velocity where the drag on a packed bed at eps carries its weight."""
import math

D, RHO_P, MU, M_AIR, R_GAS, T = 5e-4, 925.0, 1.8e-5, 0.02897, 8.314462618, 293.15


def rho_gas(p):
    return p * M_AIR / (R_GAS * T)


def beta(law, eps, s, rho, d=D, mu=MU):
    phi = 1 - eps
    re = eps * rho * s * d / mu
    if law == "koch_hill":
        if phi < 0.4:
            f0 = (1 + 3 * math.sqrt(phi / 2) + 135 / 64 * phi * math.log(phi) + 16.14 * phi) / (
                1 + 0.681 * phi - 8.48 * phi ** 2 + 8.16 * phi ** 3)
        else:
            f0 = 10 * phi / eps ** 3
        f3 = 0.0673 + 0.212 * phi + 0.0232 / eps ** 5
        return 18 * mu * eps * eps * phi * (f0 + 0.5 * f3 * re) / d ** 2
    if law == "gidaspow":
        if eps <= 0.8:  # Ergun up to and including 0.8 (as MFiX and src/coupling/drag.cpp)
            return 150 * phi * phi * mu / (eps * d * d) + 1.75 * phi * rho * s / d
        cd = 24 / re * (1 + 0.15 * re ** 0.687) if re < 1000 else 0.44
        return 0.75 * cd * eps * phi * rho * s * eps ** -2.65 / d
    if law == "beetstra":
        f = 10 * phi / eps ** 2 + eps ** 2 * (1 + 1.5 * math.sqrt(phi))
        if re > 0:
            f += 0.413 * re / (24 * eps ** 2) * (1 / eps + 3 * eps * phi + 8.4 * re ** -0.343) / (
                1 + 10 ** (3 * phi) * re ** (-(1 + 4 * phi) / 2))
        return 18 * mu * eps * phi * f / d ** 2
    raise ValueError(law)


def umf(law, eps, p):
    """Superficial velocity U at which beta(eps, U/eps) U / eps^2 = (rho_p - rho_g) g (1 - eps)."""
    rho = rho_gas(p)
    target = (RHO_P - rho) * 9.81 * (1 - eps)
    lo, hi = 0.0, 5.0
    for _ in range(200):
        u = 0.5 * (lo + hi)
        if beta(law, eps, u / eps, rho) * u / eps ** 2 < target:
            lo = u
        else:
            hi = u
    return 0.5 * (lo + hi)


if __name__ == "__main__":
    for p in [1e5, 2e5, 4e5, 8e5, 16e5]:
        print("%5.0f bar: u_mf at eps 0.42  KH %.4f  Gidaspow %.4f  Beetstra %.4f m/s" % (
            p / 1e5, umf("koch_hill", 0.42, p), umf("gidaspow", 0.42, p), umf("beetstra", 0.42, p)))
