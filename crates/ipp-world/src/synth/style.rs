//! Appearance ("look") and layout statistics of the two synthetic styles.

use crate::config::Style;

pub type Rgb = [f32; 3];

/// District kinds; each style mixes them with its own weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum District {
    OldTown,
    Suburb,
    Industrial,
    Park,
}

pub const DISTRICTS: [District; 4] = [
    District::OldTown,
    District::Suburb,
    District::Industrial,
    District::Park,
];

/// Colours and lighting.
#[derive(Debug, Clone)]
pub struct Look {
    /// Unit horizontal vector pointing towards the sun.
    pub light: [f32; 2],
    /// Metres of shadow per metre of object height (1 / tan(sun elevation)).
    pub shadow_len: f32,
    /// Brightness multiplier inside shadows, and the blue-ish sky light added there.
    pub shadow_dark: f32,
    pub shadow_sky: Rgb,
    /// Global colour balance of the camera.
    pub tint: Rgb,
    pub grass: Rgb,
    pub dry_grass: Rgb,
    pub hedge: Rgb,
    pub trees: Vec<Rgb>,
    /// Pitched-roof colours with relative weights.
    pub gable: Vec<(Rgb, f32)>,
    pub flat: Vec<(Rgb, f32)>,
    pub asphalt: Rgb,
    pub pavement: Vec<Rgb>,
    pub cars: Vec<(Rgb, f32)>,
    pub containers: Vec<Rgb>,
    pub soil: Rgb,
    pub sand: Rgb,
    pub water: Rgb,
}

/// Layout statistics.
#[derive(Debug, Clone)]
pub struct LayoutParams {
    /// Relative frequency of old town, suburb, industrial, park districts.
    pub district_weights: [f32; 4],
    /// Spacing range of the main road grid, metres.
    pub main_spacing: (f32, f32),
    /// Asphalt width of main roads and of district streets, metres.
    pub main_width: (f32, f32),
    pub street_width: (f32, f32),
    /// Largest block side per district kind before a street splits it, metres.
    pub block_max: [f32; 4],
    /// Street grid rotation range, degrees.
    pub rotation: (f32, f32),
    /// Multiplier on the probability of parked cars.
    pub car_density: f32,
    /// Multiplier on the number of trees.
    pub tree_density: f32,
}

#[must_use]
pub fn look(style: Style) -> Look {
    let norm = |x: f32, y: f32| {
        let n = (x * x + y * y).sqrt();
        [x / n, y / n]
    };
    match style {
        Style::Potsdam => Look {
            light: norm(-0.55, 0.83),
            shadow_len: 0.75,
            shadow_dark: 0.42,
            shadow_sky: [6.0, 9.0, 18.0],
            tint: [1.0, 1.0, 1.0],
            grass: [98.0, 128.0, 66.0],
            dry_grass: [146.0, 146.0, 94.0],
            hedge: [62.0, 92.0, 48.0],
            trees: vec![
                [58.0, 88.0, 48.0],
                [70.0, 98.0, 52.0],
                [48.0, 74.0, 44.0],
                [82.0, 104.0, 58.0],
                [92.0, 70.0, 60.0],
            ],
            gable: vec![
                ([168.0, 82.0, 62.0], 4.0),
                ([142.0, 66.0, 54.0], 3.0),
                ([185.0, 110.0, 80.0], 1.5),
                ([96.0, 84.0, 82.0], 1.5),
                ([70.0, 70.0, 76.0], 1.0),
            ],
            flat: vec![
                ([150.0, 150.0, 146.0], 3.0),
                ([118.0, 118.0, 116.0], 2.0),
                ([186.0, 184.0, 178.0], 1.5),
                ([84.0, 84.0, 88.0], 1.0),
                ([96.0, 116.0, 72.0], 0.4),
            ],
            asphalt: [104.0, 104.0, 102.0],
            pavement: vec![
                [152.0, 148.0, 140.0],
                [166.0, 150.0, 136.0],
                [132.0, 130.0, 128.0],
            ],
            cars: vec![
                ([220.0, 222.0, 224.0], 3.0),
                ([36.0, 38.0, 42.0], 3.0),
                ([150.0, 152.0, 156.0], 3.0),
                ([40.0, 60.0, 120.0], 1.0),
                ([150.0, 30.0, 30.0], 1.0),
                ([96.0, 96.0, 98.0], 1.5),
            ],
            containers: vec![
                [160.0, 60.0, 40.0],
                [40.0, 90.0, 150.0],
                [60.0, 120.0, 70.0],
                [200.0, 180.0, 60.0],
                [120.0, 90.0, 60.0],
            ],
            soil: [128.0, 104.0, 78.0],
            sand: [196.0, 178.0, 140.0],
            water: [44.0, 68.0, 70.0],
        },
        Style::Source => Look {
            light: norm(0.8, -0.6),
            shadow_len: 1.25,
            shadow_dark: 0.34,
            shadow_sky: [10.0, 10.0, 14.0],
            tint: [1.08, 1.0, 0.86],
            grass: [112.0, 120.0, 62.0],
            dry_grass: [160.0, 146.0, 88.0],
            hedge: [72.0, 88.0, 46.0],
            trees: vec![[66.0, 80.0, 42.0], [86.0, 92.0, 50.0], [54.0, 66.0, 40.0]],
            gable: vec![
                ([88.0, 92.0, 100.0], 4.0),
                ([62.0, 64.0, 72.0], 3.0),
                ([120.0, 112.0, 104.0], 2.0),
                ([150.0, 90.0, 64.0], 0.7),
            ],
            flat: vec![
                ([176.0, 170.0, 158.0], 3.0),
                ([130.0, 124.0, 116.0], 2.0),
                ([70.0, 66.0, 64.0], 1.0),
            ],
            asphalt: [78.0, 76.0, 74.0],
            pavement: vec![[176.0, 164.0, 140.0], [150.0, 140.0, 124.0]],
            cars: vec![
                ([210.0, 206.0, 196.0], 4.0),
                ([30.0, 30.0, 30.0], 2.0),
                ([170.0, 160.0, 140.0], 2.0),
                ([120.0, 40.0, 30.0], 1.0),
                ([40.0, 80.0, 60.0], 1.0),
            ],
            containers: vec![
                [180.0, 110.0, 40.0],
                [90.0, 90.0, 100.0],
                [150.0, 40.0, 40.0],
            ],
            soil: [150.0, 120.0, 84.0],
            sand: [208.0, 190.0, 150.0],
            water: [40.0, 60.0, 84.0],
        },
    }
}

#[must_use]
pub fn layout(style: Style) -> LayoutParams {
    match style {
        Style::Potsdam => LayoutParams {
            district_weights: [1.0, 1.3, 0.8, 0.6],
            main_spacing: (170.0, 290.0),
            main_width: (10.0, 14.0),
            street_width: (6.0, 8.0),
            block_max: [85.0, 110.0, 170.0, 1.0e9],
            rotation: (0.0, 0.0),
            car_density: 1.0,
            tree_density: 1.0,
        },
        Style::Source => LayoutParams {
            district_weights: [1.4, 0.7, 1.3, 0.3],
            main_spacing: (140.0, 220.0),
            main_width: (14.0, 18.0),
            street_width: (8.0, 10.0),
            block_max: [70.0, 90.0, 140.0, 1.0e9],
            rotation: (15.0, 35.0),
            car_density: 1.2,
            tree_density: 0.6,
        },
    }
}
