//! The one place where the paper's units (mm, mm/s, degrees) are converted to SI.

/// Metres in `v` millimetres (also m/s from mm/s).
pub const fn mm(v: f64) -> f64 {
    v * 1e-3
}

/// Radians in `v` degrees (also rad/s from deg/s).
pub const fn deg(v: f64) -> f64 {
    v * (core::f64::consts::PI / 180.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millimetres_to_metres() {
        assert_eq!(mm(360.0), 0.36);
        assert_eq!(mm(5.0), 0.005);
        assert_eq!(mm(70.0), 0.07);
    }

    #[test]
    fn degrees_to_radians() {
        assert!((deg(180.0) - core::f64::consts::PI).abs() < 1e-15);
        assert!((deg(60.0) - core::f64::consts::FRAC_PI_3).abs() < 1e-15);
        assert!((deg(90.0) - core::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }
}
