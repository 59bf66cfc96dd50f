//! Boundary conditions of the rectangle's four sides, read by the gas and by every
//! solids model.
//!
//! A side is periodic (then its opposite side must be too), or a list of patches that
//! tile it: the side's own condition where no [`Patch`] says otherwise, and each patch's
//! condition over its stretch [start, end) along the side (x along bottom and top, y
//! along left and right; a point on a patch's edge belongs to the patch). A condition
//! ([`Boundary`]) is a wall (no-slip or free-slip), a velocity inlet (the gas velocity
//! vector is prescribed) or a pressure outlet (the pressure is prescribed and the
//! velocity leaves with zero normal gradient). An inlet patch may also carry solids in
//! ([`SolidsInflow`]: their volume fraction, velocity and granular temperature), which
//! the DDPM injects as parcels and a two-fluid model takes as its solids' inflow.
//!
//! The gas and the solids look a boundary face up by the position of its centre along
//! its side ([`Boundaries::at`]); with no patches that is the side's own condition.

/// The four sides of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Bottom,
    Top,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::Left, Side::Right, Side::Bottom, Side::Top];

    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
            Side::Bottom => "bottom",
            Side::Top => "top",
        }
    }
}

/// What happens to the gas at one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boundary {
    Periodic,
    /// Impermeable wall, zero velocity.
    NoSlipWall,
    /// Impermeable wall, zero shear stress.
    FreeSlipWall,
    /// Prescribed gas velocity (m/s), both components, on the side.
    VelocityInlet {
        velocity: [f64; 2],
    },
    /// Prescribed pressure (Pa, gauge) on the side; the flow leaves with zero
    /// normal gradient of the velocity.
    PressureOutlet {
        pressure: f64,
    },
}

/// How a tangential velocity component behaves across a side, for ghost values: the
/// value one cell beyond the side is `s · (value inside) + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GhostRule {
    pub s: f64,
    pub t: f64,
}

impl Boundary {
    pub fn is_periodic(&self) -> bool {
        matches!(self, Boundary::Periodic)
    }

    /// The ghost rule for the velocity component tangential to this side, whose
    /// tangential direction is `axis` (0 = x, 1 = y). Not used for periodic sides.
    pub fn tangential_ghost(&self, axis: usize) -> GhostRule {
        match *self {
            Boundary::NoSlipWall => GhostRule { s: -1.0, t: 0.0 },
            Boundary::VelocityInlet { velocity } => GhostRule {
                s: -1.0,
                t: 2.0 * velocity[axis],
            },
            Boundary::FreeSlipWall | Boundary::PressureOutlet { .. } | Boundary::Periodic => {
                GhostRule { s: 1.0, t: 0.0 }
            }
        }
    }

    /// The prescribed normal velocity component through the side (along `axis`), if the
    /// side fixes it.
    pub fn fixed_normal_velocity(&self, axis: usize) -> Option<f64> {
        match *self {
            Boundary::NoSlipWall | Boundary::FreeSlipWall => Some(0.0),
            Boundary::VelocityInlet { velocity } => Some(velocity[axis]),
            Boundary::Periodic | Boundary::PressureOutlet { .. } => None,
        }
    }
}

/// The solids entering through an inlet patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidsInflow {
    /// Solids volume fraction of the incoming stream.
    pub volume_fraction: f64,
    /// Velocity of the incoming solids, m/s (into the domain).
    pub velocity: [f64; 2],
    /// Granular temperature of the incoming solids, m²/s².
    pub theta: f64,
    /// Parcels per cell of the incoming stream (the DDPM's parcel weight).
    pub parcels_per_cell: f64,
    /// A tag the incoming solids carry (the DDPM's parcels), for tracing.
    pub tag: u32,
}

/// A stretch [start, end) of a side (m along it) with its own condition for the gas and,
/// optionally, an inflow of solids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    pub side: Side,
    pub start: f64,
    pub end: f64,
    /// The condition the gas sees on the patch (not periodic).
    pub gas: Boundary,
    pub solids: Option<SolidsInflow>,
}

impl Patch {
    /// Whether the point `s` along the side is on the patch.
    #[inline]
    pub fn covers(&self, s: f64) -> bool {
        s >= self.start && s < self.end
    }

    /// The inward unit normal of the patch's side.
    pub fn inward(&self) -> [f64; 2] {
        self.side.inward()
    }
}

impl Side {
    /// The inward unit normal of the side.
    pub fn inward(self) -> [f64; 2] {
        match self {
            Side::Left => [1.0, 0.0],
            Side::Right => [-1.0, 0.0],
            Side::Bottom => [0.0, 1.0],
            Side::Top => [0.0, -1.0],
        }
    }
}

/// The most patches a case may give (over all sides).
pub const MAX_PATCHES: usize = 16;

/// The boundary conditions of all four sides: each side's own condition and the
/// patches that override it over parts of a side. `Copy`, with the patches in a fixed
/// array, so that a solver takes its boundaries by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundaries {
    pub left: Boundary,
    pub right: Boundary,
    pub bottom: Boundary,
    pub top: Boundary,
    /// The patches in the order given, `None` after the last ([`Boundaries::with_patch`]
    /// adds one; a literal takes them from another value, `..Boundaries::periodic()`).
    pub patches: [Option<Patch>; MAX_PATCHES],
}

impl Boundaries {
    /// The four sides' conditions, without patches.
    pub fn sides(left: Boundary, right: Boundary, bottom: Boundary, top: Boundary) -> Self {
        Boundaries {
            left,
            right,
            bottom,
            top,
            patches: [None; MAX_PATCHES],
        }
    }

    pub fn periodic() -> Self {
        Boundaries::sides(
            Boundary::Periodic,
            Boundary::Periodic,
            Boundary::Periodic,
            Boundary::Periodic,
        )
    }

    /// These boundaries with `patch` added. The caller (the case's validation) checks
    /// that it lies on a non-periodic side and overlaps no other patch there; where two
    /// overlap, the first added wins. Panics past [`MAX_PATCHES`].
    pub fn with_patch(mut self, patch: Patch) -> Self {
        let free = self.patches.iter_mut().find(|p| p.is_none());
        *free.expect("more patches than MAX_PATCHES") = Some(patch);
        self
    }

    /// The patches, in the order given.
    pub fn patches(&self) -> impl Iterator<Item = &Patch> + '_ {
        self.patches.iter().flatten()
    }

    /// The condition at the point `s` (m) along `side`: that of the patch covering it,
    /// else the side's own.
    #[inline]
    pub fn at(&self, side: Side, s: f64) -> Boundary {
        if self.patches[0].is_some()
            && let Some(p) = self.patches().find(|p| p.side == side && p.covers(s))
        {
            return p.gas;
        }
        *self.side(side)
    }

    /// The condition of the `k`-th boundary face along `side`, of width `h` (its centre
    /// at (k + ½) h).
    #[inline]
    pub fn face(&self, side: Side, k: usize, h: f64) -> Boundary {
        self.at(side, (k as f64 + 0.5) * h)
    }

    /// Every condition that occurs on `side` (its own and its patches').
    pub fn conditions_on(&self, side: Side) -> impl Iterator<Item = Boundary> + '_ {
        std::iter::once(*self.side(side)).chain(
            self.patches()
                .filter(move |p| p.side == side)
                .map(|p| p.gas),
        )
    }

    pub fn side(&self, side: Side) -> &Boundary {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
            Side::Bottom => &self.bottom,
            Side::Top => &self.top,
        }
    }

    pub fn periodic_x(&self) -> bool {
        self.left.is_periodic()
    }

    pub fn periodic_y(&self) -> bool {
        self.bottom.is_periodic()
    }

    /// Checks that periodicity is paired; returns the offending side otherwise.
    pub fn check_pairing(&self) -> Result<(), Side> {
        if self.left.is_periodic() != self.right.is_periodic() {
            return Err(if self.left.is_periodic() {
                Side::Right
            } else {
                Side::Left
            });
        }
        if self.bottom.is_periodic() != self.top.is_periodic() {
            return Err(if self.bottom.is_periodic() {
                Side::Top
            } else {
                Side::Bottom
            });
        }
        Ok(())
    }

    /// Periodic, walls on the left and right (periodic in y, as the riser), and walls
    /// all round: the kinds of side the bit-for-bit tests of the grid loops run on.
    #[cfg(test)]
    pub(crate) fn three_kinds() -> [Boundaries; 3] {
        let wall = Boundary::NoSlipWall;
        [
            Boundaries::periodic(),
            Boundaries {
                left: wall,
                right: wall,
                ..Boundaries::periodic()
            },
            Boundaries::sides(wall, wall, wall, wall),
        ]
    }

    /// True if some side or patch fixes the pressure level (then the pressure equation
    /// is not singular).
    pub fn fixes_pressure(&self) -> bool {
        self.outlet_pressure().is_some()
    }

    /// The pressure of the first outlet (sides first, then patches), if there is one.
    pub fn outlet_pressure(&self) -> Option<f64> {
        Side::ALL
            .iter()
            .map(|&s| *self.side(s))
            .chain(self.patches().map(|p| p.gas))
            .find_map(|b| match b {
                Boundary::PressureOutlet { pressure } => Some(pressure),
                _ => None,
            })
    }

    /// True if the gas enters through some side or patch.
    pub fn has_inlet(&self) -> bool {
        Side::ALL
            .iter()
            .flat_map(|&s| self.conditions_on(s))
            .any(|b| matches!(b, Boundary::VelocityInlet { .. }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A side split wall–inlet–wall: each point takes its patch's condition, the edges
    /// of a patch belong to it, and the faces by their centres.
    #[test]
    fn a_point_takes_the_condition_of_its_patch() {
        let wall = Boundary::NoSlipWall;
        let inlet = Boundary::VelocityInlet {
            velocity: [0.0, 2.0],
        };
        let b = Boundaries::sides(wall, wall, wall, Boundary::PressureOutlet { pressure: 0.0 })
            .with_patch(Patch {
                side: Side::Bottom,
                start: 0.3,
                end: 0.5,
                gas: inlet,
                solids: None,
            });
        assert_eq!(b.at(Side::Bottom, 0.1), wall);
        assert_eq!(b.at(Side::Bottom, 0.3), inlet);
        assert_eq!(b.at(Side::Bottom, 0.4999), inlet);
        assert_eq!(b.at(Side::Bottom, 0.5), wall);
        // The same stretch on another side is not patched.
        assert_eq!(b.at(Side::Left, 0.4), wall);
        // Faces of 0.1: the fourth and fifth (centres 0.35 and 0.45) are the inlet's.
        let on: Vec<usize> = (0..10)
            .filter(|&k| b.face(Side::Bottom, k, 0.1) == inlet)
            .collect();
        assert_eq!(on, [3, 4]);
        assert!(b.has_inlet() && b.fixes_pressure());
        assert_eq!(
            b.conditions_on(Side::Bottom).collect::<Vec<_>>(),
            [wall, inlet]
        );
        assert!(!Boundaries::sides(wall, wall, wall, wall).has_inlet());
    }
}
