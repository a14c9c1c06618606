//! The discretised energy of docs/model.md, its closed-form gradient and Hessian,
//! and a Newton descent that leaves saddles.

use super::params::ModelParams;
use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};

/// One design (a, c, t_B in metres) at given roll voltages.
#[derive(Debug, Clone, Copy)]
pub struct System<'a> {
    pub p: &'a ModelParams,
    pub a: f64,
    pub c: f64,
    /// Bending stiffness E_B I_B.
    pub ei: f64,
    /// Voltages on roll 1 (left) and roll 2 (right).
    pub v: [f64; 2],
    /// A dead vertical tip load (N, downwards) instead of the rolls and the
    /// plate: the buckling checkpoint.
    pub tip_load: Option<f64>,
}

/// A roll's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roll {
    pub stretch: f64,
    /// Tension (N).
    pub tension: f64,
    /// Electric field (V/m).
    pub field: f64,
}

/// Energy, gradient and Hessian at one shape.
pub struct Eval {
    pub energy: f64,
    pub grad: DVector<f64>,
    pub hess: DMatrix<f64>,
}

const SIDES: [f64; 2] = [-1.0, 1.0];

impl<'a> System<'a> {
    pub fn new(p: &'a ModelParams, a_mm: f64, c_mm: f64, t_mm: f64, v: [f64; 2]) -> System<'a> {
        let t = t_mm * 1e-3;
        System {
            p,
            a: a_mm * 1e-3,
            c: c_mm * 1e-3,
            ei: p.E_B * p.w_B * t * t * t / 12.0,
            v,
            tip_load: None,
        }
    }

    pub fn n(&self) -> usize {
        self.p.segments
    }

    fn h(&self) -> f64 {
        self.p.l_B / self.p.segments as f64
    }

    /// Tip position and angle (X, Y, theta) of a shape.
    pub fn tip(&self, phi: &DVector<f64>) -> Vector3<f64> {
        let h = self.h();
        let (mut x, mut y, mut prev) = (0.0, 0.0, 0.0);
        for &f in phi.iter() {
            let psi = 0.5 * (prev + f);
            x += h * psi.sin();
            y += h * psi.cos();
            prev = f;
        }
        Vector3::new(x, y, prev)
    }

    /// Pivot-to-pivot vector of roll `i` at tip q.
    fn span(&self, i: usize, q: &Vector3<f64>) -> Vector2<f64> {
        let (s, p) = (SIDES[i], self.p);
        let (sn, cs) = q.z.sin_cos();
        Vector2::new(
            q.x + s * self.c * cs + p.b_top * sn - s * self.a,
            q.y - s * self.c * sn + p.b_top * cs - p.b,
        )
    }

    /// Roll energy psi(lambda) and its first two derivatives in lambda.
    fn roll_energy(&self, lambda: f64, v: f64) -> (f64, f64, f64) {
        let p = self.p;
        let a = p.n * p.kappa * p.eta_b * p.L1 * p.L2 * p.L3;
        let b = 0.5 * p.n * p.kappa * p.alpha_e1 * p.eps0 * p.eps_r * (p.L1 * p.L2 / p.L3) * v * v;
        let j = lambda * lambda + 2.0 / lambda - 3.0;
        let dj = 2.0 * lambda - 2.0 / (lambda * lambda);
        let ddj = 2.0 + 4.0 / (lambda * lambda * lambda);
        let w = p.C10 * j + p.C20 * j * j + p.C30 * j * j * j;
        let dw = p.C10 + 2.0 * p.C20 * j + 3.0 * p.C30 * j * j;
        let ddw = 2.0 * p.C20 + 6.0 * p.C30 * j;
        (
            a * w - b * lambda,
            a * dw * dj - b,
            a * (ddw * dj * dj + dw * ddj),
        )
    }

    /// The rolls' states at a shape.
    pub fn rolls(&self, phi: &DVector<f64>) -> [Roll; 2] {
        let q = self.tip(phi);
        let p = self.p;
        [0, 1].map(|i| {
            let lambda = (self.span(i, &q).norm() - p.l_cr) / p.L1;
            let (_, d1, _) = self.roll_energy(lambda, self.v[i]);
            Roll {
                stretch: lambda,
                tension: d1 / p.L1,
                field: self.v[i] * lambda.sqrt() / p.L3,
            }
        })
    }

    /// Energy W(q) of the plate and rolls (or the tip load) with its
    /// gradient and Hessian in q = (X, Y, theta).
    fn tip_energy(&self, q: &Vector3<f64>) -> (f64, Vector3<f64>, Matrix3<f64>) {
        if let Some(load) = self.tip_load {
            return (load * q.y, Vector3::new(0.0, load, 0.0), Matrix3::zeros());
        }
        let p = self.p;
        let mg = p.m_TP * p.g;
        let (sn, cs) = q.z.sin_cos();
        let mut e = mg * (q.y + p.h_cm * cs);
        let mut g = Vector3::new(0.0, mg, -mg * p.h_cm * sn);
        let mut hs = Matrix3::zeros();
        hs[(2, 2)] = -mg * p.h_cm * cs;
        for (i, &s) in SIDES.iter().enumerate() {
            let dvec = self.span(i, q);
            let d = dvec.norm();
            let d_th = Vector2::new(
                -s * self.c * sn + p.b_top * cs,
                -s * self.c * cs - p.b_top * sn,
            );
            let d_thth = Vector2::new(
                -s * self.c * cs - p.b_top * sn,
                s * self.c * sn - p.b_top * cs,
            );
            let lambda = (d - p.l_cr) / p.L1;
            let (w, w1, w2) = self.roll_energy(lambda, self.v[i]);
            let f = w1 / p.L1;
            let k = w2 / (p.L1 * p.L1);
            // Derivatives of D with respect to X, Y, theta.
            let dd = [Vector2::new(1.0, 0.0), Vector2::new(0.0, 1.0), d_th];
            let gd = Vector3::new(
                dvec.dot(&dd[0]) / d,
                dvec.dot(&dd[1]) / d,
                dvec.dot(&dd[2]) / d,
            );
            let mut hd = Matrix3::zeros();
            for r in 0..3 {
                for c in 0..3 {
                    let second = if r == 2 && c == 2 {
                        dvec.dot(&d_thth)
                    } else {
                        0.0
                    };
                    hd[(r, c)] = (dd[r].dot(&dd[c]) + second) / d - gd[r] * gd[c] / d;
                }
            }
            e += w;
            g += f * gd;
            hs += k * gd * gd.transpose() + f * hd;
        }
        (e, g, hs)
    }

    /// Energy alone.
    pub fn energy(&self, phi: &DVector<f64>) -> f64 {
        let h = self.h();
        let mut e = 0.0;
        let mut prev = 0.0;
        for &f in phi.iter() {
            e += (f - prev) * (f - prev);
            prev = f;
        }
        e * self.ei / (2.0 * h) + self.tip_energy(&self.tip(phi)).0
    }

    /// Energy, gradient and Hessian, in closed form (chain rule through the
    /// tip's X, Y and theta).
    pub fn eval(&self, phi: &DVector<f64>) -> Eval {
        let n = self.n();
        let h = self.h();
        let kb = self.ei / h;
        let q = self.tip(phi);
        let (w, gw, hw) = self.tip_energy(&q);
        // Segment angles and their sines and cosines (segment k = 1..n at k-1).
        let psi: Vec<f64> = (0..n)
            .map(|k| 0.5 * (if k == 0 { 0.0 } else { phi[k - 1] } + phi[k]))
            .collect();
        let (sn, cs): (Vec<f64>, Vec<f64>) = psi.iter().map(|p| p.sin_cos()).unzip();
        // Jacobian rows of X, Y, theta in the nodal angles (node j = phi[j]
        // touches segments j and j+1).
        let mut jac = DMatrix::zeros(3, n);
        for j in 0..n {
            let (s_next, c_next) = if j + 1 < n {
                (sn[j + 1], cs[j + 1])
            } else {
                (0.0, 0.0)
            };
            jac[(0, j)] = 0.5 * h * (cs[j] + c_next);
            jac[(1, j)] = -0.5 * h * (sn[j] + s_next);
        }
        jac[(2, n - 1)] = 1.0;
        let mut e = 0.0;
        let mut grad = DVector::zeros(n);
        let mut hess = DMatrix::zeros(n, n);
        for j in 0..n {
            let prev = if j == 0 { 0.0 } else { phi[j - 1] };
            e += 0.5 * kb * (phi[j] - prev) * (phi[j] - prev);
            grad[j] += kb * (phi[j] - prev);
            hess[(j, j)] += kb;
            if j > 0 {
                grad[j - 1] -= kb * (phi[j] - prev);
                hess[(j - 1, j - 1)] += kb;
                hess[(j - 1, j)] -= kb;
                hess[(j, j - 1)] -= kb;
            }
        }
        e += w;
        grad += jac.transpose() * gw;
        hess += jac.transpose() * hw * &jac;
        // Second derivatives of X and Y: tridiagonal.
        for j in 0..n {
            let (s_next, c_next) = if j + 1 < n {
                (sn[j + 1], cs[j + 1])
            } else {
                (0.0, 0.0)
            };
            hess[(j, j)] += -0.25 * h * (gw.x * (sn[j] + s_next) + gw.y * (cs[j] + c_next));
            if j + 1 < n {
                let off = -0.25 * h * (gw.x * sn[j + 1] + gw.y * cs[j + 1]);
                hess[(j, j + 1)] += off;
                hess[(j + 1, j)] += off;
            }
        }
        Eval {
            energy: e,
            grad,
            hess,
        }
    }

    /// The initial shape of docs/model.md for a plate angle theta0 (radians).
    pub fn start_shape(&self, theta0: f64) -> DVector<f64> {
        let n = self.n();
        DVector::from_fn(n, |k, _| {
            let s = (k + 1) as f64 / n as f64;
            theta0 * (1.0 - (std::f64::consts::PI * s / 2.0).cos())
        })
    }

    /// Newton descent from `phi`: Cholesky steps where the Hessian is
    /// positive definite; elsewhere the eigen-decomposition with absolute
    /// eigenvalues, so that saddles repel; a backtracking line search on the
    /// energy. Returns the minimum, or `None` if it does not converge.
    pub fn minimise(&self, phi: DVector<f64>) -> Option<DVector<f64>> {
        self.descend(phi, false)
    }

    /// The same descent with the tip angle held at its value in `phi`
    /// (the shape's other angles free): the beam a moment at the top plate
    /// holds there. The moment is the energy's slope in the tip angle,
    /// `eval(..).grad[n - 1]` at the result.
    pub fn minimise_held(&self, phi: DVector<f64>) -> Option<DVector<f64>> {
        self.descend(phi, true)
    }

    /// The energy, gradient and Hessian with the tip angle held: its
    /// gradient entry zero and its Hessian row and column decoupled.
    fn eval_held(&self, phi: &DVector<f64>, hold: bool) -> Eval {
        let mut ev = self.eval(phi);
        if hold {
            let n = self.n() - 1;
            ev.grad[n] = 0.0;
            ev.hess.row_mut(n).fill(0.0);
            ev.hess.column_mut(n).fill(0.0);
            ev.hess[(n, n)] = self.ei / self.h();
        }
        ev
    }

    fn descend(&self, mut phi: DVector<f64>, hold: bool) -> Option<DVector<f64>> {
        let tol = 1e-10 * self.ei / self.h();
        for _ in 0..300 {
            let ev = self.eval_held(&phi, hold);
            let gnorm = ev.grad.norm();
            let chol = ev.hess.clone().cholesky();
            if gnorm < tol {
                if chol.is_some() {
                    return Some(phi);
                }
                // A saddle: leave it along the most negative curvature.
                let eig = ev.hess.clone().symmetric_eigen();
                let (k, _) = eig.eigenvalues.argmin();
                let dir = eig.eigenvectors.column(k).into_owned();
                let step = 1e-3 * dir;
                let (up, down) = (&phi + &step, &phi - &step);
                phi = if self.energy(&up) <= self.energy(&down) {
                    up
                } else {
                    down
                };
                continue;
            }
            let step = match &chol {
                Some(c) => -c.solve(&ev.grad),
                None => {
                    let eig = ev.hess.clone().symmetric_eigen();
                    let floor = 1e-6 * self.ei / self.h();
                    let mut s = DVector::zeros(self.n());
                    for (k, &l) in eig.eigenvalues.iter().enumerate() {
                        let v = eig.eigenvectors.column(k);
                        s -= v * (v.dot(&ev.grad) / l.abs().max(floor));
                    }
                    s
                }
            };
            // Keep steps physical: no more than 0.3 rad at any node.
            let big = step.amax();
            let step = if big > 0.3 { step * (0.3 / big) } else { step };
            let slope = ev.grad.dot(&step);
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..50 {
                let trial = &phi + t * &step;
                let e = self.energy(&trial);
                if e.is_finite()
                    && (e <= ev.energy + 1e-4 * t * slope
                        || (chol.is_some()
                            && t == 1.0
                            && self.eval_held(&trial, hold).grad.norm() < gnorm))
                {
                    phi = trial;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                // Round-off floor: accept when already near a minimum.
                return (gnorm < 1e3 * tol && chol.is_some()).then_some(phi);
            }
        }
        None
    }

    /// Whether the Hessian at `phi` is positive definite.
    pub fn is_stable(&self, phi: &DVector<f64>) -> bool {
        self.eval(phi).hess.cholesky().is_some()
    }
}
