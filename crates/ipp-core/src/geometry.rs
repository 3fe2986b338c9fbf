use serde::{Deserialize, Serialize};
use std::fmt;

/// A UAV position in the world frame, metres. The camera always looks straight down.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// East, along image columns, m.
    pub x: f64,
    /// South, along image rows, m.
    pub y: f64,
    /// Altitude above ground, m.
    pub z: f64,
}

impl Pose {
    /// The pose at `(x, y, z)` metres.
    #[must_use]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }

    /// Euclidean (3D) distance, the quantity the flight-time model consumes.
    #[must_use]
    pub fn distance(&self, other: &Pose) -> f64 {
        let (dx, dy, dz) = (other.x - self.x, other.y - self.y, other.z - self.z);
        (dx * dx + dy * dy + dz * dz).sqrt()
    }

    /// Finite coordinates and a positive altitude: a pose a camera can take.
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite() && self.z > 0.0
    }

    /// `[x, y, z]`, the form of `planner.starting_position`.
    #[must_use]
    pub fn to_array(&self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

impl From<[f64; 3]> for Pose {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

impl fmt::Display for Pose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({:.2}, {:.2}, {:.2})", self.x, self.y, self.z)
    }
}

/// Axis-aligned rectangle in world metres, `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Rect {
    /// Smallest `x` (west edge), inclusive.
    pub x0: f64,
    /// Smallest `y` (north edge), inclusive.
    pub y0: f64,
    /// Largest `x` (east edge), exclusive.
    pub x1: f64,
    /// Largest `y` (south edge), exclusive.
    pub y1: f64,
}

impl Rect {
    /// `[x0, x1) x [y0, y1)`; nothing is checked.
    #[must_use]
    pub const fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Self { x0, y0, x1, y1 }
    }

    /// Extent along `x`, m.
    #[must_use]
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// Extent along `y`, m.
    #[must_use]
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// True when `other` lies entirely inside `self` (a small tolerance absorbs
    /// floating-point noise of footprints that touch the border exactly).
    #[must_use]
    pub fn contains(&self, other: &Rect) -> bool {
        const EPS: f64 = 1e-9;
        other.x0 >= self.x0 - EPS
            && other.y0 >= self.y0 - EPS
            && other.x1 <= self.x1 + EPS
            && other.y1 <= self.y1 + EPS
    }
}

impl fmt::Display for Rect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "[{:.2}, {:.2}] x [{:.2}, {:.2}] m",
            self.x0, self.x1, self.y0, self.y1
        )
    }
}
