//! Value parsers for numbers and addresses whose checks clap does not have:
//! each flag's value is typed where it is parsed, and a bad one is named by
//! clap with its flag.

use std::net::{SocketAddr, ToSocketAddrs};

/// A positive, finite number.
pub(super) fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("'{s}' is not a positive number")),
    }
}

/// A finite number of zero or more.
pub(super) fn non_negative(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("'{s}' is not a number of zero or more")),
    }
}

/// A whole number of at least 1.
pub(super) fn at_least_one(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(format!("'{s}' is not a whole number of at least 1")),
    }
}

/// HOST:PORT, resolved now.
pub(super) fn peer(s: &str) -> Result<SocketAddr, String> {
    s.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .ok_or_else(|| format!("'{s}' is not a reachable host:port"))
}

/// Two numbers, `A,B`.
pub(super) fn pair(s: &str) -> Result<(f64, f64), String> {
    let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match s.split_once(',').map(|(a, b)| (num(a), num(b))) {
        Some((Some(a), Some(b))) => Ok((a, b)),
        _ => Err(format!("'{s}': expected two numbers, A,B")),
    }
}

/// Two positive numbers `MIN,MAX` with MIN <= MAX.
pub(super) fn range(s: &str) -> Result<(f64, f64), String> {
    match pair(s)? {
        (lo, hi) if lo > 0.0 && lo <= hi => Ok((lo, hi)),
        _ => Err(format!("'{s}': expected MIN,MAX with 0 < MIN <= MAX")),
    }
}

/// Two names, `A,B`.
pub(super) fn two_names(s: &str) -> Result<(String, String), String> {
    match s.split_once(',') {
        Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() && !b.contains(',') => {
            Ok((a.trim().to_string(), b.trim().to_string()))
        }
        _ => Err(format!("'{s}': expected two names, A,B")),
    }
}
