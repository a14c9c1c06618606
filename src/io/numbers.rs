//! Small numeric helpers: a fast hash for seeds, NaN read back from JSON's
//! null, distinct sorted values.

/// FNV-1a, 64 bits: a fast content hash for manifests and seeds (not for
/// anything adversarial).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

/// Reads a number that serde_json wrote as null (it writes NaN and the
/// infinities so) back as NaN: `#[serde(deserialize_with = "nan_if_null")]`.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    use serde::Deserialize;
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// NaN, for `#[serde(default = "nan")]`.
pub fn nan() -> f64 {
    f64::NAN
}

/// The distinct finite values, sorted (values within 1e-9 are one).
pub fn distinct(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    v
}
