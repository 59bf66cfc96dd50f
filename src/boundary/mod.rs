//! Boundary conditions of the gas phase, one per side of the rectangle.
//!
//! A side is periodic (then its opposite side must be too), a wall (no-slip or
//! free-slip), a velocity inlet (the gas velocity vector is prescribed on the side) or a
//! pressure outlet (the pressure is prescribed on the side and the velocity leaves with
//! zero normal gradient).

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

/// The boundary conditions of all four sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundaries {
    pub left: Boundary,
    pub right: Boundary,
    pub bottom: Boundary,
    pub top: Boundary,
}

impl Boundaries {
    pub fn periodic() -> Self {
        Boundaries {
            left: Boundary::Periodic,
            right: Boundary::Periodic,
            bottom: Boundary::Periodic,
            top: Boundary::Periodic,
        }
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
            Boundaries {
                left: wall,
                right: wall,
                bottom: wall,
                top: wall,
            },
        ]
    }

    /// True if some side fixes the pressure level (then the pressure equation is not
    /// singular).
    pub fn fixes_pressure(&self) -> bool {
        Side::ALL
            .iter()
            .any(|&s| matches!(self.side(s), Boundary::PressureOutlet { .. }))
    }
}
