//! Checks of configuration values, one field at a time: each names the field it checks and
//! quotes the value it was given, so that a scenario error points at the keyword at fault.

use glam::DVec3;

use crate::SimError;

/// `v` must be finite on every axis; the error names `field` and quotes `v`.
pub fn finite(field: &str, v: DVec3) -> Result<(), SimError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SimError::config(
            field,
            format!("must be finite, got {:?}", v.to_array()),
        ))
    }
}

/// `x` must be finite; the error names `field` and quotes `x`.
pub fn finite_scalar(field: &str, x: f64) -> Result<(), SimError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(SimError::config(field, format!("must be finite, got {x}")))
    }
}

/// `x` must be finite and above zero (`unit` names its unit in the message, `m` say).
pub fn positive(field: &str, x: f64, unit: &str) -> Result<(), SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(SimError::config(
            field,
            format!("must be > 0 {unit}, got {x}"),
        ))
    }
}

/// The box `[lo, hi]` (m): each corner finite, `hi` above `lo` on every axis and the extent
/// `hi − lo` finite. `at` is the path of the box (`domain`, `insert[0].region`); errors name
/// `at.lo` or `at.hi`.
pub fn bounds(at: &str, lo: DVec3, hi: DVec3) -> Result<(), SimError> {
    let sep = if at.is_empty() { "" } else { "." };
    finite(&format!("{at}{sep}lo"), lo)?;
    finite(&format!("{at}{sep}hi"), hi)?;
    if let Some(a) = (0..3).find(|&a| hi[a] <= lo[a]) {
        return Err(SimError::config(
            format!("{at}{sep}hi"),
            format!(
                "must exceed `{at}{sep}lo` on every axis (m): along {} hi = {} and lo = {}",
                ["x", "y", "z"][a],
                hi[a],
                lo[a]
            ),
        ));
    }
    if !(hi - lo).is_finite() {
        return Err(SimError::config(
            format!("{at}{sep}hi"),
            format!(
                "the extent `{at}{sep}hi` − `{at}{sep}lo` is not finite: {:?} m",
                (hi - lo).to_array()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_its_field_and_value() {
        let e = finite("walls[0].point", DVec3::new(f64::NAN, 0.0, 0.0)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid `walls[0].point`: must be finite, got [NaN, 0.0, 0.0]"
        );
        let e = positive("walls[0].radius", -1.0, "m").unwrap_err();
        assert!(e.to_string().contains("got -1"), "{e}");
        let e = bounds("domain", DVec3::splat(-1e308), DVec3::splat(1e308)).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let e = bounds("domain", DVec3::ZERO, DVec3::new(1.0, 0.0, 1.0)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("invalid `domain.hi`: must exceed `domain.lo`"),
            "{e}"
        );
        assert!(bounds("domain", DVec3::ZERO, DVec3::ONE).is_ok());
    }
}
