//! Driver noise (docs/safety.md, "Driver noise"): the Ornstein-Uhlenbeck
//! term has the configured variance and correlation time, a seed gives one
//! run, and the thread count does not matter.

use cavsim::scenario::Scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A stable ring (src/sim/tests.rs's parameters) of 22 delayed FVDM drivers
/// with the given `humans.noise`.
fn ring(noise: &str, duration: f64) -> String {
    format!(
        r#"name = "noisy_ring"
seed = 11
[road]
type = "ring"
length = 230.0
[time]
dt = 0.05
duration = {duration}
warmup = 10.0
[vehicles]
count = 22
length = 4.5
[humans]
model = "fvdm"
tau = 0.25
params = {{ alpha = 2.0, beta = 0.5, v0 = 8.0, m = 0.15, bf = 10.0, bc = 5.0 }}
safety = {{ decel = 6.0 }}
{noise}
[cav]
penetration = 0.0
gains = {{ k1 = 0.0, k2 = 0.5, k3 = 0.1 }}
[output]
trajectories = false
plots = false
"#
    )
}

#[test]
fn noise_term_has_the_configured_variance_and_correlation_time() {
    let (sigma, tau): (f64, f64) = (0.3, 2.0);
    let sc = Scenario::parse(
        &ring(
            &format!("noise = {{ sigma = {sigma}, tau = {tau} }}"),
            100.0,
        ),
        Path::new("n.toml"),
    )
    .unwrap();
    let mut sim = sc.build(11).unwrap().sim;
    let (n, steps, dt) = (sim.n, 40_000usize, sim.dt);
    let mut xs = vec![Vec::with_capacity(steps); n];
    for _ in 0..steps {
        sim.step();
        for (i, x) in xs.iter_mut().enumerate() {
            x.push(sim.noise_of(i));
        }
    }
    // sample variance and lag-one autocorrelation over all drivers (the
    // process has mean zero)
    let total = (n * steps) as f64;
    let var = xs.iter().flatten().map(|x| x * x).sum::<f64>() / total;
    let lag1 = xs
        .iter()
        .map(|x| x.windows(2).map(|w| w[0] * w[1]).sum::<f64>())
        .sum::<f64>()
        / (n * (steps - 1)) as f64;
    let rho = lag1 / var;
    let tau_hat = -dt / rho.ln();
    // standard errors: var(s^2) = 2 sigma^4 tau / T for an OU process
    // observed for T in all; var(rho) = (1 - rho^2) / N for AR(1)
    let t_all = total * dt;
    let se_var = (2.0 * sigma.powi(4) * tau / t_all).sqrt();
    let rho0 = (-dt / tau).exp();
    let se_rho = ((1.0 - rho0 * rho0) / total).sqrt();
    let se_tau = tau * se_rho / (rho0 * (dt / tau));
    assert!(
        (var - sigma * sigma).abs() < 4.0 * se_var,
        "variance {var} vs {} (se {se_var})",
        sigma * sigma
    );
    assert!(
        (tau_hat - tau).abs() < 4.0 * se_tau,
        "correlation time {tau_hat} vs {tau} (se {se_tau})"
    );
    // and the drivers' processes are independent of each other
    let cross = xs[0].iter().zip(&xs[1]).map(|(a, b)| a * b).sum::<f64>() / steps as f64;
    assert!(cross.abs() < 4.0 * se_var, "cross-covariance {cross}");
}

fn final_state(text: &str, seed: u64) -> Vec<f64> {
    let sc = Scenario::parse(text, Path::new("n.toml")).unwrap();
    let mut b = sc.build(seed).unwrap();
    for _ in 0..4000 {
        b.sim.step();
    }
    b.sim.x
}

#[test]
fn a_seed_gives_one_run_and_noise_off_is_deterministic_and_quiet() {
    let noisy = ring(
        "noise = { sigma = { dist = \"uniform\", low = 0.1, high = 0.4 }, tau = 1.5 }",
        200.0,
    );
    let a = final_state(&noisy, 4);
    assert_eq!(a, final_state(&noisy, 4));
    assert_ne!(a, final_state(&noisy, 5));
    // without noise the stable ring stays in uniform flow
    let quiet = final_state(&ring("", 200.0), 4);
    assert_eq!(quiet, final_state(&ring("", 200.0), 5));
    let gaps: Vec<f64> = quiet.windows(2).map(|w| w[0] - w[1]).collect();
    assert!(gaps.iter().all(|g| (g - 230.0 / 22.0).abs() < 1e-9));
    assert_ne!(a, quiet);
}

fn sweep(sc: &Path, out: &Path, jobs: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_cavsim"))
        .arg("sweep")
        .arg(sc)
        .args([
            "--penetration",
            "0,0.1",
            "--seeds",
            "3",
            "--jobs",
            jobs,
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(out.join("sweep.csv")).unwrap()
}

#[test]
fn noisy_sweeps_do_not_depend_on_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let p: PathBuf = tmp.path().join("noisy.toml");
    std::fs::write(&p, ring("noise = { sigma = 0.3, tau = 2.0 }", 60.0)).unwrap();
    let one = sweep(&p, &tmp.path().join("one"), "1");
    let two = sweep(&p, &tmp.path().join("two"), "2");
    assert_eq!(one, two);
    // the noise moves the humans: the speed spread is not zero
    let line = one.lines().nth(1).unwrap();
    let head: Vec<&str> = one.lines().next().unwrap().split(',').collect();
    let c = head.iter().position(|h| *h == "speed_std").unwrap();
    let sd: f64 = line.split(',').nth(c).unwrap().parse().unwrap();
    assert!(sd > 0.01, "{line}");
}
