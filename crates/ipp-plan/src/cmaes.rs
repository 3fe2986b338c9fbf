//! A compact CMA-ES (Hansen's `(mu/mu_w, lambda)` strategy with rank-one and rank-mu covariance
//! updates and cumulative step-size adaptation, default parameters of Hansen's tutorial, 2016).
//!
//! Written here because the `cmaes` crate (0.2.2) offers seeding but neither per-coordinate
//! initial standard deviations nor box bounds, and pulls in nalgebra.
//!
//! - Per-coordinate initial stds (pycma's `CMA_stds`): the initial covariance is
//!   `diag(stds^2)` and the initial step size `sigma0`, so coordinate `i` starts with standard
//!   deviation `sigma0 * stds[i]`. CMA-ES is invariant under this affine rescaling, so this
//!   equals optimising in rescaled coordinates.
//! - Box bounds: each sample is mirrored back into the box (reflection with period twice the
//!   width) and the repaired sample both is evaluated and enters the update, so the mean, a
//!   convex combination of repaired samples, stays feasible and no penalty weight has to be
//!   tuned to the objective's scale (pycma's default `BoundTransform` also maps into the box
//!   without a penalty).
//! - The eigendecomposition of the covariance (cyclic Jacobi) is refreshed every generation,
//!   which is cheap for the planner's 15 dimensions.
use crate::PlanError;
use ipp_core::config_error::{at_least, ensure, positive};
use ipp_core::{ConfigError, WithinSection};
use rand::Rng;

/// Options of [`minimize`]; [`CmaesOptions::new`] gives Hansen's defaults for a dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaesOptions {
    /// Initial step size.
    pub sigma0: f64,
    /// Initial standard deviation of each coordinate, in units of `sigma0`.
    pub stds: Vec<f64>,
    /// Lower bounds (`-inf` for none).
    pub lower: Vec<f64>,
    /// Upper bounds (`+inf` for none).
    pub upper: Vec<f64>,
    /// Offspring per generation (lambda).
    pub population_size: usize,
    /// Maximum number of generations.
    pub max_iter: usize,
    /// Stop when the objective values of the latest generation and of the recent best values
    /// span less than this.
    pub tol_fun: f64,
    /// Stop when every coordinate's standard deviation is below this.
    pub tol_x: f64,
}

impl CmaesOptions {
    /// Unbounded, unit stds, `lambda = 4 + floor(3 ln n)`, pycma's default generation limit.
    #[must_use]
    pub fn new(dim: usize) -> Self {
        let n = dim.max(1) as f64;
        let population_size = 4 + (3.0 * n.ln()).floor() as usize;
        Self {
            sigma0: 1.0,
            stds: vec![1.0; dim],
            lower: vec![f64::NEG_INFINITY; dim],
            upper: vec![f64::INFINITY; dim],
            population_size,
            max_iter: 100 + (150.0 * (n + 3.0).powi(2) / (population_size as f64).sqrt()) as usize,
            tol_fun: 1e-11,
            tol_x: 1e-11,
        }
    }

    /// Checks the options against a start point of `dim` coordinates; keys are named
    /// under `cmaes`.
    fn validate(&self, dim: usize) -> Result<(), ConfigError> {
        ensure(dim > 0, "x0", dim, "needs at least one coordinate")?;
        for (key, v) in [
            ("stds", &self.stds),
            ("lower", &self.lower),
            ("upper", &self.upper),
        ] {
            ensure(
                v.len() == dim,
                key,
                v.len(),
                &format!("length differs from the start point's {dim}"),
            )?;
        }
        positive("sigma0", self.sigma0)?;
        ensure(
            self.stds.iter().all(|s| *s > 0.0 && s.is_finite()),
            "stds",
            &self.stds,
            "must be positive and finite",
        )?;
        ensure(
            self.lower
                .iter()
                .zip(&self.upper)
                .all(|(l, u)| l.partial_cmp(u).is_some_and(|o| o.is_le())),
            "lower",
            &self.lower,
            "must not exceed cmaes.upper",
        )?;
        at_least("population_size", self.population_size, 2)
    }
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// `max_iter` generations ran.
    MaxIter,
    /// The latest generation's and the recent best values spanned less than `tol_fun`.
    TolFun,
    /// Every coordinate's standard deviation fell below `tol_x`.
    TolX,
}

/// The best point ever evaluated and run statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaesResult {
    /// The best point (inside the bounds).
    pub x: Vec<f64>,
    /// Its objective value, the lowest seen.
    pub f: f64,
    /// Objective evaluations made.
    pub evaluations: usize,
    /// Generations run.
    pub iterations: usize,
    /// Which criterion ended the run.
    pub stop: Stop,
}

/// Mirrors `x` into `[lo, hi]`.
fn reflect(x: f64, lo: f64, hi: f64) -> f64 {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => {
            let w = hi - lo;
            if w <= 0.0 {
                return lo;
            }
            let t = (x - lo).rem_euclid(2.0 * w);
            lo + if t > w { 2.0 * w - t } else { t }
        }
        (true, false) if x < lo => 2.0 * lo - x,
        (false, true) if x > hi => 2.0 * hi - x,
        _ => x,
    }
}

/// Standard normal sample (Box–Muller).
fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Eigendecomposition of the symmetric `n x n` row-major `a` by cyclic Jacobi rotations:
/// returns the eigenvalues and the eigenvectors as the columns of a row-major matrix.
fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|p| (p + 1..n).map(move |q| (p, q)))
            .map(|(p, q)| a[p * n + q] * a[p * n + q])
            .sum();
        let diag: f64 = (0..n).map(|i| a[i * n + i] * a[i * n + i]).sum();
        if off <= 1e-30 * diag || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
                let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// Minimises `f` from `x0` (clipped into the bounds). Deterministic for a given `rng` state.
pub fn minimize(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    opts: &CmaesOptions,
    rng: &mut impl Rng,
) -> Result<CmaesResult, PlanError> {
    let n = x0.len();
    opts.validate(n).within("cmaes")?;
    let nf = n as f64;
    let lambda = opts.population_size;
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu)
        .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
        .collect();
    let sum: f64 = raw.iter().sum();
    let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
    let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
    let cs = (mueff + 2.0) / (nf + mueff + 5.0);
    let ds = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
    let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
    let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
    let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
    let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
    let history_len = 10 + (30.0 * nf / lambda as f64).ceil() as usize;

    let mut mean: Vec<f64> = (0..n)
        .map(|i| x0[i].clamp(opts.lower[i], opts.upper[i]))
        .collect();
    let mut sigma = opts.sigma0;
    let mut cov = vec![0.0; n * n];
    for i in 0..n {
        cov[i * n + i] = opts.stds[i] * opts.stds[i];
    }
    let (mut ps, mut pc) = (vec![0.0; n], vec![0.0; n]);
    let mut xs = vec![vec![0.0; n]; lambda];
    let mut ys = vec![vec![0.0; n]; lambda];
    let mut fs = vec![0.0; lambda];
    let mut order: Vec<usize> = (0..lambda).collect();
    let mut best = (mean.clone(), f64::INFINITY);
    let mut recent_best = std::collections::VecDeque::with_capacity(history_len);
    let mut evaluations = 0;
    let mut z = vec![0.0; n];

    for generation in 0..opts.max_iter {
        let (eigenvalues, basis) = symmetric_eigen(&cov, n);
        let d: Vec<f64> = eigenvalues.iter().map(|e| e.max(1e-300).sqrt()).collect();
        for k in 0..lambda {
            z.iter_mut().for_each(|zi| *zi = normal(rng));
            for i in 0..n {
                let y: f64 = (0..n).map(|j| basis[i * n + j] * d[j] * z[j]).sum();
                let x = reflect(mean[i] + sigma * y, opts.lower[i], opts.upper[i]);
                xs[k][i] = x;
                ys[k][i] = (x - mean[i]) / sigma;
            }
            let v = f(&xs[k]);
            fs[k] = if v.is_nan() { f64::INFINITY } else { v };
            evaluations += 1;
        }
        order.sort_by(|&a, &b| fs[a].total_cmp(&fs[b]));
        if fs[order[0]] < best.1 {
            best = (xs[order[0]].clone(), fs[order[0]]);
        }

        let yw: Vec<f64> = (0..n)
            .map(|i| (0..mu).map(|r| weights[r] * ys[order[r]][i]).sum())
            .collect();
        for i in 0..n {
            mean[i] = reflect(mean[i] + sigma * yw[i], opts.lower[i], opts.upper[i]);
        }
        // C^{-1/2} yw = B D^{-1} B^T yw
        let bt_yw: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| basis[i * n + j] * yw[i]).sum::<f64>() / d[j])
            .collect();
        let ps_scale = (cs * (2.0 - cs) * mueff).sqrt();
        for i in 0..n {
            let inv_sqrt_c_yw: f64 = (0..n).map(|j| basis[i * n + j] * bt_yw[j]).sum();
            ps[i] = (1.0 - cs) * ps[i] + ps_scale * inv_sqrt_c_yw;
        }
        let ps_norm = ps.iter().map(|p| p * p).sum::<f64>().sqrt();
        let hsig = ps_norm / (1.0 - (1.0 - cs).powi(2 * (generation as i32 + 1))).sqrt()
            < (1.4 + 2.0 / (nf + 1.0)) * chi_n;
        let hsig = f64::from(u8::from(hsig));
        let pc_scale = hsig * (cc * (2.0 - cc) * mueff).sqrt();
        for i in 0..n {
            pc[i] = (1.0 - cc) * pc[i] + pc_scale * yw[i];
        }
        let decay = 1.0 - c1 - cmu + (1.0 - hsig) * c1 * cc * (2.0 - cc);
        for i in 0..n {
            for j in 0..=i {
                let rank_mu: f64 = (0..mu)
                    .map(|r| weights[r] * ys[order[r]][i] * ys[order[r]][j])
                    .sum();
                let c = decay * cov[i * n + j] + c1 * pc[i] * pc[j] + cmu * rank_mu;
                cov[i * n + j] = c;
                cov[j * n + i] = c;
            }
        }
        sigma *= ((cs / ds) * (ps_norm / chi_n - 1.0)).exp();

        if recent_best.len() == history_len {
            recent_best.pop_front();
        }
        recent_best.push_back(fs[order[0]]);
        let span = |it: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            hi - lo
        };
        let iterations = generation + 1;
        let stop = if (0..n).all(|i| sigma * cov[i * n + i].sqrt() < opts.tol_x) {
            Some(Stop::TolX)
        } else if recent_best.len() == history_len
            && span(&mut fs.iter().copied()) < opts.tol_fun
            && span(&mut recent_best.iter().copied()) < opts.tol_fun
        {
            Some(Stop::TolFun)
        } else {
            None
        };
        if let Some(stop) = stop {
            return Ok(CmaesResult {
                x: best.0,
                f: best.1,
                evaluations,
                iterations,
                stop,
            });
        }
    }
    Ok(CmaesResult {
        x: best.0,
        f: best.1,
        evaluations,
        iterations: opts.max_iter,
        stop: Stop::MaxIter,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
            .sum()
    }

    fn run(f: fn(&[f64]) -> f64, x0: f64, sigma0: f64, n: usize, seed: u64) -> CmaesResult {
        let opts = CmaesOptions {
            sigma0,
            tol_fun: 1e-14,
            ..CmaesOptions::new(n)
        };
        minimize(f, &vec![x0; n], &opts, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
    }

    #[test]
    fn eigen_of_a_known_matrix() {
        let (vals, vecs) = symmetric_eigen(&[2.0, 1.0, 1.0, 2.0], 2);
        let mut sorted = vals.clone();
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 1.0).abs() < 1e-12 && (sorted[1] - 3.0).abs() < 1e-12);
        // A v = lambda v for each column.
        for k in 0..2 {
            let (v0, v1) = (vecs[k], vecs[2 + k]);
            assert!((2.0 * v0 + v1 - vals[k] * v0).abs() < 1e-12);
        }
    }

    /// Linear convergence on the sphere; the evaluation counts are those of Hansen's
    /// reference runs within a factor of ~2 (about 100 n^1.x evaluations to 1e-10).
    #[test]
    fn sphere_converges_linearly() {
        for (n, max_evals) in [(5, 2_000), (15, 6_000)] {
            let r = run(sphere, 3.0, 2.0, n, 1);
            assert!(r.f < 1e-10, "n={n}: f = {}", r.f);
            assert!(
                r.evaluations < max_evals,
                "n={n}: {} evaluations",
                r.evaluations
            );
        }
    }

    /// Rosenbrock: the curved valley is learnt and the global optimum (1, ..., 1) found.
    #[test]
    fn rosenbrock_reaches_the_global_optimum() {
        for (n, max_evals) in [(5, 10_000), (15, 25_000)] {
            let r = run(rosenbrock, 0.0, 0.5, n, 3);
            assert!(r.f < 1e-8, "n={n}: f = {}", r.f);
            assert!(
                r.x.iter().all(|v| (v - 1.0).abs() < 1e-3),
                "n={n}: {:?}",
                r.x
            );
            assert!(
                r.evaluations < max_evals,
                "n={n}: {} evaluations",
                r.evaluations
            );
        }
    }

    #[test]
    fn a_seed_reproduces_the_run() {
        let a = run(rosenbrock, 0.0, 0.5, 5, 42);
        let b = run(rosenbrock, 0.0, 0.5, 5, 42);
        let c = run(rosenbrock, 0.0, 0.5, 5, 43);
        assert_eq!(a, b);
        assert_ne!(a.evaluations, 0);
        assert_ne!(a.x, c.x);
    }

    #[test]
    fn bounds_hold_and_the_optimum_on_the_bound_is_found() {
        let mut outside = 0;
        let opts = CmaesOptions {
            lower: vec![-1.0; 3],
            upper: vec![1.0; 3],
            ..CmaesOptions::new(3)
        };
        let r = minimize(
            |x| {
                outside += usize::from(x.iter().any(|v| v.abs() > 1.0));
                x.iter().map(|v| (v - 5.0).powi(2)).sum()
            },
            &[0.0; 3],
            &opts,
            &mut ChaCha8Rng::seed_from_u64(0),
        )
        .unwrap();
        assert_eq!(outside, 0);
        assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-6), "{:?}", r.x);
    }

    #[test]
    fn per_coordinate_stds_scale_the_first_generation() {
        let opts = CmaesOptions {
            stds: vec![100.0, 0.01],
            population_size: 2000,
            max_iter: 1,
            ..CmaesOptions::new(2)
        };
        let mut points = Vec::new();
        minimize(
            |x| {
                points.push([x[0], x[1]]);
                0.0
            },
            &[0.0, 0.0],
            &opts,
            &mut ChaCha8Rng::seed_from_u64(5),
        )
        .unwrap();
        let sd = |k: usize| {
            (points.iter().map(|p| p[k] * p[k]).sum::<f64>() / points.len() as f64).sqrt()
        };
        assert!((sd(0) / 100.0 - 1.0).abs() < 0.1, "{}", sd(0));
        assert!((sd(1) / 0.01 - 1.0).abs() < 0.1, "{}", sd(1));
    }

    #[test]
    fn bad_options_are_named() {
        let opts = CmaesOptions {
            stds: vec![1.0],
            ..CmaesOptions::new(2)
        };
        let err = minimize(
            sphere,
            &[0.0, 0.0],
            &opts,
            &mut ChaCha8Rng::seed_from_u64(0),
        )
        .unwrap_err();
        assert!(err.to_string().contains("cmaes.stds"));
    }

    #[test]
    fn reflection() {
        assert_eq!(reflect(1.5, 0.0, 1.0), 0.5);
        assert_eq!(reflect(-0.25, 0.0, 1.0), 0.25);
        assert_eq!(reflect(2.25, 0.0, 1.0), 0.25);
        assert_eq!(reflect(-3.0, -1.0, f64::INFINITY), 1.0);
        assert_eq!(reflect(7.0, f64::NEG_INFINITY, f64::INFINITY), 7.0);
    }
}
