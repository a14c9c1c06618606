//! docs/model.md's checkpoints.

use nalgebra::DVector;
use tracker::model::{predict, ModelParams, Preset, System};
use tracker::params::RunParams;
use tracker::protocol::Stability;

fn design(a: f64, c: f64, t: f64) -> RunParams {
    RunParams {
        a_mm: a,
        c_mm: c,
        t_mm: t,
    }
}

fn calibrated() -> ModelParams {
    ModelParams::preset(Preset::Calibrated)
}

#[test]
fn cantilever_buckles_at_euler_load() {
    let p = calibrated();
    let mut sys = System::new(&p, 15.0, 18.0, 1.35, [0.0, 0.0]);
    let euler = std::f64::consts::PI.powi(2) * sys.ei / (4.0 * p.l_B * p.l_B);
    let straight = DVector::zeros(p.segments);
    let (mut lo, mut hi) = (0.5 * euler, 1.5 * euler);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        sys.tip_load = Some(mid);
        if sys.is_stable(&straight) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let rel = (lo / euler - 1.0).abs();
    eprintln!("buckling load {lo:.6} N, Euler {euler:.6} N, rel. error {rel:.2e}");
    assert!(rel < 1e-3);
}

#[test]
fn gradient_and_hessian_match_finite_differences() {
    let p = calibrated();
    let sys = System::new(&p, 15.0, 21.0, 1.40, [1800.0, 300.0]);
    let n = p.segments;
    let phi = DVector::from_fn(n, |k, _| {
        0.2 * ((k + 1) as f64 / n as f64) + 0.01 * (k as f64).sin()
    });
    let ev = sys.eval(&phi);
    assert!((ev.energy - sys.energy(&phi)).abs() < 1e-12 * ev.energy.abs().max(1e-9));
    let h = 1e-6;
    let mut worst_g: f64 = 0.0;
    let mut worst_h: f64 = 0.0;
    let gscale = ev.grad.amax();
    let hscale = ev.hess.amax();
    for j in 0..n {
        let mut up = phi.clone();
        let mut dn = phi.clone();
        up[j] += h;
        dn[j] -= h;
        let g = (sys.energy(&up) - sys.energy(&dn)) / (2.0 * h);
        worst_g = worst_g.max((g - ev.grad[j]).abs() / gscale);
        let col = (sys.eval(&up).grad - sys.eval(&dn).grad) / (2.0 * h);
        for i in 0..n {
            worst_h = worst_h.max((col[i] - ev.hess[(i, j)]).abs() / hscale);
        }
    }
    eprintln!("relative errors: gradient {worst_g:.2e}, Hessian {worst_h:.2e}");
    assert!(worst_g < 1e-6 && worst_h < 1e-6);
}

#[test]
fn literal_best_design_is_monostable_at_16_3() {
    let pr = predict(
        &ModelParams::preset(Preset::Literal),
        &design(15.0, 18.0, 1.35),
    )
    .unwrap();
    eprintln!("literal peak {:.2}", pr.peak_deg);
    assert!((pr.peak_deg.abs() - 16.3).abs() < 0.3);
    assert_eq!(pr.class, Stability::Monostable);
}

#[test]
fn calibrated_best_design_matches_paper() {
    let pr = predict(&calibrated(), &design(15.0, 18.0, 1.35)).unwrap();
    eprintln!(
        "peak {:.2} held {:.2} stable0 {:?} stable_on {:?} snap {:?} field {:.2} strain {:.4} init {:.4}",
        pr.peak_deg, pr.held_deg, pr.stable_unactuated_deg, pr.stable_actuated_deg, pr.snap_v,
        pr.field_max_v_per_um, pr.strain_max, pr.strain_initial
    );
    assert!(
        (pr.peak_deg.abs() - 24.0).abs() < 0.15,
        "peak {}",
        pr.peak_deg
    );
    assert!(pr.bistable_unactuated && !pr.bistable_actuated);
    assert_eq!(pr.class, Stability::Bistable);
    assert_eq!(pr.stable_unactuated_deg.len(), 2);
    for s in &pr.stable_unactuated_deg {
        assert!((s.abs() - 10.4).abs() < 0.3, "stable state {s}");
    }
    // The upright state is an equilibrium but not stable.
    let params = calibrated();
    let sys = System::new(&params, 15.0, 18.0, 1.35, [0.0, 0.0]);
    assert!(!sys.is_stable(&DVector::zeros(40)));
    assert!(
        (pr.held_deg.abs() - 10.4).abs() < 0.3,
        "held {}",
        pr.held_deg
    );
    assert!(pr.held_deg * pr.peak_deg > 0.0, "held on the pushed side");
    let snap = pr.snap_v.expect("snaps");
    assert!((250.0..=550.0).contains(&snap), "snap at {snap} V");
    assert!((pr.field_max_v_per_um - 76.8).abs() < 1.0);
    assert!((pr.strain_max - 0.486).abs() < 0.005);
    assert!((pr.strain_initial - 0.41).abs() < 0.01);
}

#[test]
fn calibrated_a18c30t140_is_monostable_at_8_5() {
    let pr = predict(&calibrated(), &design(18.0, 30.0, 1.40)).unwrap();
    eprintln!("peak {:.2}", pr.peak_deg);
    assert!((pr.peak_deg.abs() - 8.5).abs() < 0.3);
    assert_eq!(pr.class, Stability::Monostable);
}

#[test]
fn peak_grows_as_a_c_and_t_decrease() {
    let p = calibrated();
    let peak = |a, c, t| predict(&p, &design(a, c, t)).unwrap().peak_deg.abs();
    for t in [1.35, 1.50] {
        for a in [15.0, 18.0] {
            let cs: Vec<f64> = [18.0, 21.0, 24.0, 27.0, 30.0]
                .iter()
                .map(|&c| peak(a, c, t))
                .collect();
            assert!(
                cs.windows(2).all(|w| w[0] > w[1]),
                "c trend at a={a} t={t}: {cs:?}"
            );
        }
        assert!(peak(15.0, 24.0, t) > peak(18.0, 24.0, t));
    }
    assert!(peak(15.0, 24.0, 1.35) > peak(15.0, 24.0, 1.40));
    assert!(peak(18.0, 30.0, 1.45) > peak(18.0, 30.0, 1.50));
}

#[test]
fn thin_beams_latch() {
    let p = calibrated();
    assert_eq!(
        predict(&p, &design(15.0, 18.0, 1.15)).unwrap().class,
        Stability::Latched
    );
    assert_ne!(
        predict(&p, &design(15.0, 18.0, 1.25)).unwrap().class,
        Stability::Latched
    );
}

#[test]
fn converged_in_segments() {
    let mut peaks = Vec::new();
    for n in [32, 40, 64] {
        let mut p = calibrated();
        p.segments = n;
        peaks.push(predict(&p, &design(15.0, 18.0, 1.35)).unwrap().peak_deg);
    }
    eprintln!("peaks for N = 32, 40, 64: {peaks:?}");
    assert!(peaks.iter().all(|p| (p - peaks[1]).abs() < 0.2));
}

/// The holding moment at 0 V: zero at every stable state the model finds
/// (and at the upright saddle of the bi-stable design), equal to the slope
/// of the held-angle energy (a finite difference of the constrained
/// minimum), and the paper's order of stiffness for a mono-stable design.
#[test]
fn holding_moment_vanishes_at_the_stable_states_and_is_the_energys_slope() {
    let p = calibrated();
    let d = design(15.0, 18.0, 1.35);
    let angles: Vec<f64> = (-600..=600).map(|k| k as f64 * 0.025).collect();
    let curve = tracker::model::moment_curve(&p, &d, &angles).unwrap();
    let zeros: Vec<f64> = curve
        .windows(2)
        .filter(|w| w[0].moment_nm.signum() != w[1].moment_nm.signum())
        .map(|w| {
            let f = w[0].moment_nm / (w[0].moment_nm - w[1].moment_nm);
            w[0].alpha_deg + f * (w[1].alpha_deg - w[0].alpha_deg)
        })
        .collect();
    let states = predict(&p, &d).unwrap().stable_unactuated_deg;
    assert_eq!(states.len(), 2, "{states:?}");
    assert_eq!(zeros.len(), 3, "{zeros:?}");
    for s in &states {
        assert!(
            zeros.iter().any(|z| (z - s).abs() < 0.02),
            "{s} not among {zeros:?}"
        );
    }
    assert!(zeros.iter().any(|z| z.abs() < 0.02), "upright: {zeros:?}");
    // The moment is dE/d(alpha) of the energy minimised with the angle held.
    let energy = |alpha: f64| {
        let sys = System::new(&p, d.a_mm, d.c_mm, d.t_mm, [0.0, 0.0]);
        let mut phi = sys.start_shape(-alpha.to_radians());
        phi = sys.minimise_held(phi).unwrap();
        sys.energy(&phi)
    };
    let a = 5.0f64;
    let h = 1e-3;
    let slope = (energy(a + h) - energy(a - h)) / (2.0 * h.to_radians());
    let m = tracker::model::moment_curve(&p, &d, &[a]).unwrap()[0].moment_nm;
    assert!(
        (slope - m).abs() < 1e-4 * m.abs().max(1e-6),
        "dE/dalpha {slope} vs moment {m}"
    );
    // Mono-stable a18c18t140: 0.31e-3 N m/deg over +-10 degrees (the paper
    // measures 0.33e-3).
    let mono = design(18.0, 18.0, 1.40);
    let c = tracker::model::moment_curve(&p, &mono, &[-10.0, 10.0]).unwrap();
    let k = (c[1].moment_nm - c[0].moment_nm) / 20.0;
    assert!((2.5e-4..3.8e-4).contains(&k), "{k}");
}
