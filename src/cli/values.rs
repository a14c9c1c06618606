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

/// A number above one.
pub(super) fn above_one(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 1.0 => Ok(v),
        _ => Err(format!("'{s}' is not a number above 1")),
    }
}

/// One number `S` (as `S,S`) or `MIN,MAX` with MIN <= MAX.
pub(super) fn one_or_range(s: &str) -> Result<(f64, f64), String> {
    let one = s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    match (one, pair(s)) {
        (Some(v), _) => Ok((v, v)),
        (None, Ok((lo, hi))) if lo <= hi => Ok((lo, hi)),
        _ => Err(format!("'{s}': expected S or MIN,MAX with MIN <= MAX")),
    }
}

/// Two whole numbers, `A,B`.
pub(super) fn two_counts(s: &str) -> Result<(usize, usize), String> {
    let n = |x: &str| x.trim().parse::<usize>().ok();
    match s.split_once(',').map(|(a, b)| (n(a), n(b))) {
        Some((Some(a), Some(b))) => Ok((a, b)),
        _ => Err(format!("'{s}': expected two whole numbers, A,B")),
    }
}

/// Three names, `A,B,C`.
pub(super) fn three_names(s: &str) -> Result<[String; 3], String> {
    let v: Vec<String> = s.split(',').map(|x| x.trim().to_string()).collect();
    match <[String; 3]>::try_from(v) {
        Ok(n) if n.iter().all(|x| !x.is_empty()) => Ok(n),
        _ => Err(format!("'{s}': expected three names, TIME,LEFT,RIGHT")),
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
