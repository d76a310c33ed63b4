#!/usr/bin/env python3
# The second variation of the edge-invariant variant (models/src/edge_invariant_wetting.rs)
# about its three binary-edge profiles, Table 1 parameters; see docs/variants.md.
"""Second variation of the edge-invariant variant's free energy about each binary-edge
profile, off the edge along the radial direction from the third phase k:
phi_i = (1-eta) t, phi_j = (1-eta)(1-t), phi_k = eta.  Table 1 parameters."""
import sympy as sp, numpy as np
T, R, Vm = 450.0, 8.31, 1e-5
gA = -5.0e3
G0 = {  # phase -> (A, B, C) in J/mol
 'L': (gA, -0.5*gA, -0.5*gA), 'S': (-0.5*gA, 0.25*gA, -0.5*gA), 'V': (-gA, -2*gA, 0.5*gA)}
W = {'LS': 1.24e5, 'LV': 1.54e5, 'SV': 3.22e5}
eps2 = {'L': 7.38e-11, 'S': 4.32e-9, 'V': 4.54e-9}
W_LSV = 0.0
RT = R*T
B = np.array([[np.exp(-G0[p][k]/RT) for k in range(3)] for p in 'LSV'])
a = np.linalg.solve(B, np.ones(3))
mu = np.array([RT*np.log(a[0]/a[2]), RT*np.log(a[1]/a[2]), 0.0])  # J/mol, relative to C
omega_eq = RT*np.log(a[2])  # J/mol
P = lambda p: p**3*(10-15*p+6*p**2)

# symbolic energy density along the radial family
t, tp, eta, etap = sp.symbols('t tp eta etap')
Gi, Gj, Gk, Wij, Wik, Wjk, Wt, cij, cik, cjk = sp.symbols('Gi Gj Gk Wij Wik Wjk Wt cij cik cjk')
pi, pj, pk = (1-eta)*t, (1-eta)*(1-t), eta
dpi, dpj, dpk = -etap*t + (1-eta)*tp, -etap*(1-t) - (1-eta)*tp, etap
Ps = lambda p: p**3*(10-15*p+6*p**2)
h = lambda k, i, j: Ps(k) + 30*i*j*k**2*(k*(i+j) + i*j)
bulk = (h(pi, pj, pk)*Gi + h(pj, pi, pk)*Gj + h(pk, pi, pj)*Gk
        + Wij*pi**2*pj**2*(1+4*pk) + Wik*pi**2*pk**2*(1+4*pj) + Wjk*pj**2*pk**2*(1+4*pi)
        + Wt*pi**2*pj**2*pk**2)/Vm
cross = lambda x, dx, y, dy: x*dy - y*dx
grad = (cij/2*(1+4*pk)*cross(pi, dpi, pj, dpj)**2 + cik/2*(1+4*pj)*cross(pi, dpi, pk, dpk)**2
        + cjk/2*(1+4*pi)*cross(pj, dpj, pk, dpk)**2)
e = bulk + grad
first = [sp.simplify(sp.diff(e, v).subs({eta: 0, etap: 0})) for v in (eta, etap)]
print("first variation terms (must be 0):", first)
c2 = sp.diff(e, eta, 2).subs({eta: 0, etap: 0})/2
b2 = sp.diff(e, eta, etap).subs({eta: 0, etap: 0})
a2 = sp.diff(e, etap, 2).subs({eta: 0, etap: 0})/2
print("a =", sp.factor(a2)); print("b =", sp.factor(b2)); print("c =", sp.collect(sp.expand(c2), [Gi, Gj, Gk]))
args = (t, tp, Gi, Gj, Gk, Wij, Wik, Wjk, Wt, cij, cik, cjk)
fa, fb, fc = (sp.lambdify(args, q, 'numpy') for q in (a2, b2, c2))

def edge(i, j, k):
    pair = lambda x, y: W[''.join(sorted(x+y, key='LSV'.index))]
    kap = eps2[i] + eps2[j]
    def composition(tt):
        w = {i: P(tt), j: P(1-tt), k: 0.0}
        c = np.array([sum(w[m]*G0[m][s] for m in 'LSV') for s in range(3)]) - mu
        e = np.exp(-(c - c.min())/RT); x = e/e.sum()
        om = -RT*np.log(np.exp(-c.min()/RT)*e.sum())
        return x, om
    def domega(tt):
        x, om = composition(tt)
        return (om + pair(i, j)*tt**2*(1-tt)**2 - omega_eq)/Vm
    # t(z) from t' = sqrt(2 Δω/κ), RK4 from t = 1/2 both ways
    ell = np.sqrt(kap/(32*max(domega(s) for s in np.linspace(0.05, 0.95, 19))))
    h = ell/40; n = 2400
    f = lambda tt: np.sqrt(max(2*domega(min(max(tt, 0.0), 1.0))/kap, 0.0))
    def run(sign):
        ts = [0.5]
        for _ in range(n):
            y = ts[-1]
            k1 = f(y); k2 = f(y+sign*h/2*k1); k3 = f(y+sign*h/2*k2); k4 = f(y+sign*h*k3)
            ts.append(y + sign*h/6*(k1+2*k2+2*k3+k4))
        return ts
    tz = np.array(run(-1)[::-1][:-1] + run(1))
    z = (np.arange(len(tz)) - n)*h
    tpz = np.array([f(s) for s in tz])
    G = {m: np.array([np.dot(composition(s)[0], G0[m]) for s in tz]) for m in 'LSV'}
    vals = [G[i], G[j], G[k], pair(i, j), pair(i, k), pair(j, k), W_LSV,
            eps2[i]+eps2[j], eps2[i]+eps2[k], eps2[j]+eps2[k]]
    A = fa(tz, tpz, *vals)*np.ones_like(tz); Bc = fb(tz, tpz, *vals)*np.ones_like(tz)
    C = fc(tz, tpz, *vals)*np.ones_like(tz)
    V = C - 0.5*np.gradient(Bc, h)
    # -(A eta')' + V eta, Dirichlet at both ends
    N = len(z) - 2
    Am = 0.5*(A[:-1] + A[1:])
    M = np.zeros((N, N))
    for r in range(N):
        M[r, r] = (Am[r] + Am[r+1])/h**2 + V[r+1]
        if r > 0: M[r, r-1] = -Am[r]/h**2
        if r < N-1: M[r, r+1] = -Am[r+1]/h**2
    lam, vec = np.linalg.eigh(M)
    scale = pair(i, j)/Vm
    sig = np.trapezoid(kap*tpz**2, z)
    vmin = V.min()
    print(f"{i}{j} (off: {k}): sigma_edge = {sig:.6f} J/m², lowest eigenvalue λ/(W_ij/V_m) = {lam[0]/scale:+.4e}, "
          f"min V/(W_ij/V_m) = {vmin/scale:+.3e} at t = {tz[np.argmin(V)]:.3f}, next λ {lam[1]/scale:+.3e}")
for i, j, k in [('L', 'S', 'V'), ('L', 'V', 'S'), ('S', 'V', 'L')]:
    edge(i, j, k)
