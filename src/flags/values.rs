//! Value parsers for numbers and addresses whose checks clap does not have:
//! each flag's value is typed where it is parsed, and a bad one is named by
//! clap with its flag.

use std::net::{SocketAddr, ToSocketAddrs};

/// A number from `lo` to `hi` (`unit`): every number a flag takes has a
/// finite range, checked here, where it is parsed (docs/safety.md).
pub(super) fn within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a number from {lo} to {hi}{unit}")),
    }
}

/// A whole number from `lo` to `hi`.
pub(super) fn count(
    lo: usize,
    hi: usize,
) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync + 'static {
    move |s: &str| match s.trim().parse::<usize>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!("'{s}' is not a whole number from {lo} to {hi}")),
    }
}

/// HOST:PORT, resolved now; port 0 (no port: nothing would receive) is
/// refused.
pub(super) fn peer(s: &str) -> Result<SocketAddr, String> {
    let addr = s
        .to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| format!("'{s}' is not a reachable host:port"))?;
    if addr.port() == 0 {
        return Err(format!(
            "'{s}': port 0 is no port a receiver listens on; give the receiver's port"
        ));
    }
    Ok(addr)
}

/// Two numbers, `A,B`.
pub(super) fn pair(s: &str) -> Result<(f64, f64), String> {
    let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match s.split_once(',').map(|(a, b)| (num(a), num(b))) {
        Some((Some(a), Some(b))) => Ok((a, b)),
        _ => Err(format!("'{s}': expected two numbers, A,B")),
    }
}

/// Two numbers `MIN,MAX` from `lo` to `hi` (`unit`) with MIN <= MAX.
pub(super) fn range_within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<(f64, f64), String> + Clone + Send + Sync + 'static {
    move |s: &str| match pair(s)? {
        (a, b) if lo <= a && a <= b && b <= hi => Ok((a, b)),
        _ => Err(format!(
            "'{s}': expected MIN,MAX with {lo} <= MIN <= MAX <= {hi}{unit}"
        )),
    }
}

/// `FROM,TO` with `lo <= FROM < TO <= hi` (`unit`): a span to step
/// through, never empty.
pub(super) fn span_within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<(f64, f64), String> + Clone + Send + Sync + 'static {
    move |s: &str| match pair(s)? {
        (a, b) if lo <= a && a < b && b <= hi => Ok((a, b)),
        _ => Err(format!(
            "'{s}': expected FROM,TO with {lo} <= FROM < TO <= {hi}{unit}"
        )),
    }
}

/// One number `S` (as `S,S`) or `MIN,MAX`, from `lo` to `hi` (`unit`).
pub(super) fn one_or_range_within(
    lo: f64,
    hi: f64,
    unit: &'static str,
) -> impl Fn(&str) -> Result<(f64, f64), String> + Clone + Send + Sync + 'static {
    let range = range_within(lo, hi, unit);
    move |s: &str| match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (lo..=hi).contains(&v) => Ok((v, v)),
        _ => range(s).map_err(|_| format!("'{s}': expected S or MIN,MAX, from {lo} to {hi}{unit}")),
    }
}

/// Two whole numbers `A,B`, each at most `hi`.
pub(super) fn two_counts(
    hi: usize,
) -> impl Fn(&str) -> Result<(usize, usize), String> + Clone + Send + Sync + 'static {
    move |s: &str| {
        let n = |x: &str| x.trim().parse::<usize>().ok().filter(|v| *v <= hi);
        match s.split_once(',').map(|(a, b)| (n(a), n(b))) {
            Some((Some(a), Some(b))) => Ok((a, b)),
            _ => Err(format!(
                "'{s}': expected two whole numbers A,B of at most {hi}"
            )),
        }
    }
}

/// Two names, `A,B`.
/// A force unit's name (N, mN, kN, gf, kgf, lbf).
pub(super) fn force_unit(s: &str) -> Result<tracker::compliance::ForceUnit, String> {
    tracker::compliance::ForceUnit::parse(s.trim()).ok_or_else(|| {
        format!(
            "'{s}': expected one of {}",
            tracker::compliance::ForceUnit::names()
        )
    })
}

pub(super) fn two_names(s: &str) -> Result<(String, String), String> {
    match s.split_once(',') {
        Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() && !b.contains(',') => {
            Ok((a.trim().to_string(), b.trim().to_string()))
        }
        _ => Err(format!("'{s}': expected two names, A,B")),
    }
}
