//! Thermal boundary conditions on named boundaries and their time functions: fixed temperature
//! (constant, ramp, exponential approach), heat flux, and convection `h (T - T_inf)`.

/// A prescribed value as a function of time (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeFunction {
    Constant(f64),
    /// From `start` at t = 0 linearly to `end` at t = `duration`, then `end`.
    Ramp {
        start: f64,
        end: f64,
        duration: f64,
    },
    /// `end + (start - end) exp(-t / tau)`.
    Exponential {
        start: f64,
        end: f64,
        tau: f64,
    },
}

impl TimeFunction {
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            TimeFunction::Constant(v) => v,
            TimeFunction::Ramp {
                start,
                end,
                duration,
            } => {
                if t >= duration {
                    end
                } else {
                    start + (end - start) * (t / duration).max(0.0)
                }
            }
            TimeFunction::Exponential { start, end, tau } => end + (start - end) * (-t / tau).exp(),
        }
    }
}

/// A boundary condition applied to the edges of one named boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoundaryCondition {
    /// Fixed temperature (K) on the boundary's nodes.
    Temperature(TimeFunction),
    /// Heat flux into the body (W/m^2); negative draws heat out.
    Flux(f64),
    /// Convection: heat into the body `h (T_inf - T)` (h in W/(m^2 K)).
    Convection { h: f64, ambient: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_functions() {
        let r = TimeFunction::Ramp {
            start: 0.0,
            end: 10.0,
            duration: 2.0,
        };
        assert_eq!(r.at(0.0), 0.0);
        assert_eq!(r.at(1.0), 5.0);
        assert_eq!(r.at(5.0), 10.0);
        let e = TimeFunction::Exponential {
            start: 100.0,
            end: 0.0,
            tau: 1.0,
        };
        assert!((e.at(1.0) - 100.0 * (-1.0f64).exp()).abs() < 1e-12);
        assert_eq!(TimeFunction::Constant(3.0).at(7.0), 3.0);
    }
}
