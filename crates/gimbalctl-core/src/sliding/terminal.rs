//! The regularised terminal power `sig^(q/p)(e)` of the surface (module docs of
//! [`crate::sliding`]: the terminal singularity).

use crate::math::{Real, lit, sign};

/// `sig^r(e)` regularised inside `|e| < ε` (module docs), with its constants computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalPower<T> {
    exponent: T,
    band: T,
    pub(super) l1: T,
    pub(super) l2: T,
}

impl<T: Real> TerminalPower<T> {
    /// The function for exponent `r = q/p` and band half-width `ε > 0`.
    pub fn new(exponent: T, band: T) -> Self {
        let two: T = lit(2.0);
        Self {
            exponent,
            band,
            l1: (two - exponent) * band.powf(exponent - T::one()),
            l2: (exponent - T::one()) * band.powf(exponent - two),
        }
    }

    /// Value and slope at `e`.
    pub fn eval(&self, e: T) -> (T, T) {
        let magnitude = e.abs();
        if magnitude >= self.band {
            // One power serves both: |e|^(r-1) = |e|^r / |e| (|e| ≥ ε > 0 here).
            let power = magnitude.powf(self.exponent);
            (power * sign(e), self.exponent * power / magnitude)
        } else {
            let two: T = lit(2.0);
            (
                self.l1 * e + self.l2 * e * magnitude,
                self.l1 + two * self.l2 * magnitude,
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regularised_terminal_power_is_c1_at_the_band_edge() {
        let (r, eps) = (5.0f64 / 9.0, 1e-3);
        let terminal = TerminalPower::new(r, eps);
        for sign in [1.0, -1.0] {
            let edge = sign * eps;
            let (outside, outside_slope) = terminal.eval(edge);
            let (inside, inside_slope) = terminal.eval(edge * (1.0 - 1e-12));
            // sig^r(ε) = ε^r = 0.02154...; slope r ε^(r-1) = 12.0 (both matched from inside).
            assert!((outside - sign * eps.powf(r)).abs() < 1e-15);
            assert!((outside_slope - r * eps.powf(r - 1.0)).abs() < 1e-9);
            assert!((inside - outside).abs() < 1e-12);
            assert!((inside_slope - outside_slope).abs() < 1e-6);
        }
        // At e = 0 the slope is l1 = (2 - r) ε^(r-1) = (13/9)·21.54 = 31.1, finite.
        let (value, slope) = terminal.eval(0.0);
        assert_eq!(value, 0.0);
        assert!((slope - (2.0 - r) * eps.powf(r - 1.0)).abs() < 1e-9);
    }
}
