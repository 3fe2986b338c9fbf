//! RIT-18 (Kemker et al. 2018; 18 classes plus background, grey label values 0..=18)
//! merged into 6 classes as the T-RO framework trains on it (dmar-bonn/bayesian_erfnet
//! `RIT18Dataset.merge`: its `Maps.MERGE` table, then `Maps.CONTIGUOS` renumbering).
//! `ipp config import` writes both into `simulator.generic` for `simulator.name: rit18`.

use crate::config::ClassMerge;
use ipp_core::PaletteEntry;

/// The merged classes. The reference numbers them only: the names say what was merged,
/// the label colours are ours (class 0 black, as every palette's ignore class).
#[must_use]
pub fn rit18_palette() -> Vec<PaletteEntry> {
    [
        ("ignore (background, small objects)", [0, 0, 0]),
        ("asphalt, road markings, vehicles", [128, 128, 128]),
        ("vegetation (trees, grass, other)", [0, 160, 0]),
        ("building", [0, 0, 255]),
        ("rocks and sand", [230, 200, 120]),
        ("water (lake, pond)", [0, 170, 255]),
    ]
    .into_iter()
    .map(|(name, colour)| PaletteEntry {
        name: name.to_owned(),
        colour,
    })
    .collect()
}

/// RIT-18 label value -> merged class, as the reference maps them: 0 other/background,
/// 5 person, 6 lifeguard chair, 7 picnic table, 8 black and 9 white wood panel, 10
/// landing pad, 11 buoy and 255 become ignore; 1 road markings, 4 vehicle, 18 asphalt
/// class 1; 2 tree, 13 other vegetation, 14 grass class 2; 3 building class 3; 12
/// rocks, 15 sand class 4; 16 lake, 17 pond class 5.
#[must_use]
pub fn rit18_class_merge() -> Vec<ClassMerge> {
    let rows: [(u8, &[u16]); 6] = [
        (0, &[0, 5, 6, 7, 8, 9, 10, 11, 255]),
        (1, &[1, 4, 18]),
        (2, &[2, 13, 14]),
        (3, &[3]),
        (4, &[12, 15]),
        (5, &[16, 17]),
    ];
    rows.into_iter()
        .map(|(class, values)| ClassMerge {
            class,
            values: values.to_vec(),
            colours: Vec::new(),
        })
        .collect()
}
