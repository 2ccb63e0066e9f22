"""The paper's equations transcribed independently of fara_drake, for the tests.

numpy, vectorised over the joints, written from the printed equations (and the readings of
docs/paper-notes.md where the print has a typo); nothing here calls the code under test.
The only shared piece is the arm's model: the plant of the URDF, from Drake."""

import numpy as np

from fara_drake.plant.model import make_plant


def spow(x, a):
    """[x]^a = |x|^a sign(x), section 2.1."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(x == 0, 0.0, np.abs(x) ** a * np.sign(x))


def dpow(x, a):
    """|x|^(a-1) for the derivative terms a |x|^(a-1) xdot (a >= 1 here, or x != 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(x) ** (a - 1.0)


def arr(*xs):
    return [np.asarray(x, dtype=float) for x in xs]


def paper_a1(p, e, edot):
    """(45): s = edot + C0 e; (46): w = C0 edot + M0 sign(s) + M1 s."""
    C0, M0, M1 = arr(p.C0, p.M0, p.M1)
    s = edot + C0 * e
    return C0 * edot + M0 * np.sign(s) + M1 * s, s


def paper_a2(p, e, edot):
    """(47)-(48)."""
    C1, C2, th1, th2, M0, M1 = arr(p.C1, p.C2, p.theta1, p.theta2, p.M0, p.M1)
    s = e + C1 * spow(e, th1) + C2 * spow(edot, th2)
    phi2 = (1 + C1 * th1 * dpow(e, th1)) * np.abs(edot) ** (2 - th2) * np.sign(edot) / (C2 * th2)
    return phi2 + M0 * np.sign(s) + M1 * s, s


@np.errstate(divide="ignore", invalid="ignore")  # unused np.where branches
def paper_a3(p, e, edot):
    """(49)-(51); v and v_dot of (50) switch at |e| = zeta (outer branch on the edge)."""
    C3, C4, th3, th4, zeta, M0, M2, chi2 = arr(
        p.C3, p.C4, p.theta3, p.theta4, p.zeta, p.M0, p.M2, p.chi2
    )
    outer = np.abs(e) >= zeta
    v = np.where(outer, spow(e, th3), zeta ** (th3 - 1) * e)
    v_dot = np.where(outer, th3 * dpow(e, th3) * edot, zeta ** (th3 - 1) * edot)
    s = edot + C3 * v + C4 * spow(e, th4)
    phi3 = C3 * v_dot + C4 * th4 * dpow(e, th4) * edot
    return phi3 + M0 * np.sign(s) + M2 * spow(s, chi2), s


def paper_iota(th7, l):
    """The iota coefficients printed below eq (56)."""
    return (
        (th7 - 2) * (th7 - 3) * l ** (th7 - 1) / 2,
        (1 - th7) * (th7 - 3) * l ** (th7 - 2),
        (th7 - 1) * (th7 - 2) * l ** (th7 - 3) / 2,
    )


@np.errstate(divide="ignore", invalid="ignore")  # unused np.where branches
def paper_a4_surface(p, e, edot):
    """(53)-(55) with s's C6 e (paper-notes reading 5) and iota2 [e]^2 = |e| e (reading 8):
    (s, phi4)."""
    C5, C6, C7, th5, th7, l = arr(p.C5, p.C6, p.C7, p.theta5, p.theta7, p.l)
    i1, i2, i3 = paper_iota(th7, l)
    outer = np.abs(e) >= l
    om = np.where(outer, spow(e, th7), i1 * e + i2 * np.abs(e) * e + i3 * e**3)
    om_dot = np.where(
        outer,
        th7 * dpow(e, th7) * edot,
        i1 * edot + 2 * i2 * np.abs(e) * edot + 3 * i3 * e**2 * edot,
    )
    s = edot + C5 * spow(e, th5) + C6 * e + C7 * om
    phi4 = C5 * th5 * dpow(e, th5) * edot + C6 * edot + C7 * om_dot
    return s, phi4


def paper_a4(p, e, edot):
    """(56) without the observer term: w = phi4 + M3 sign s + M4 [s]^chi4 + M5 s + M6 [s]^chi6."""
    M3, M4, M5, M6, chi4, chi6 = arr(p.M3, p.M4, p.M5, p.M6, p.chi4, p.chi6)
    s, phi4 = paper_a4_surface(p, e, edot)
    return phi4 + M3 * np.sign(s) + M4 * spow(s, chi4) + M5 * s + M6 * spow(s, chi6), s


@np.errstate(divide="ignore", invalid="ignore")  # unused np.where branches
def paper_a5(p, e, edot, qddot_d, phi_hat):
    """(22)-(24), (30)-(31), (36)-(38): (tau, s, psi)."""
    a, th, vs, al, pb, b, mu, eps, lam, hb = arr(
        p.a, p.vartheta, p.varsigma, p.alpha, p.phi_bar, p.b, p.mu, p.epsilon, p.lambda_, p.Hbar
    )
    pe = al ** np.sign(np.abs(e) - 1)
    z = th + (1 - th) * np.exp(-vs * np.abs(e))
    z_dot = -vs * (1 - th) * np.exp(-vs * np.abs(e)) * np.sign(e) * edot
    kap = np.where(e == 0, e, spow(e, pe))
    kap_dot = np.where(e == 0, edot, pe * dpow(e, pe) * edot)
    s = edot + 2 * a / z * kap
    psi = 2 * a / z**2 * (kap_dot * z - kap * z_dot)
    delta = mu + (1 - mu) * np.exp(-eps * np.abs(s))
    omega = lam ** np.sign(np.abs(s) - 1)
    tau_r = hb * (pb * np.sign(s) + 2 * b / delta * spow(s, omega))
    return phi_hat + hb * (qddot_d + psi) + tau_r, s, psi


def paper_inverse_dynamics(q, qdot, qddot, factor=0.9):
    """Hhat qddot + Vhat qdot + ghat = 0.9 (H qddot + V qdot + g), from a fresh plant."""
    plant = make_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.r_[q, qdot])
    H = plant.CalcMassMatrix(context)
    return factor * (
        H @ qddot + plant.CalcBiasTerm(context) - plant.CalcGravityGeneralizedForces(context)
    )
