use ipp_core::Rect;
use ipp_map::bench::{sweep_footprints, synthetic_prediction};
use ipp_map::{MapperConfig, TerrainMap};
fn main() {
    let out = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    for (name, cfg, img, step) in [
        (
            "paper",
            MapperConfig {
                map_boundary: [1500, 1200],
                ..MapperConfig::default()
            },
            [400usize, 400usize],
            23.0,
        ),
        (
            "coarse",
            MapperConfig {
                map_boundary: [600, 600],
                ground_resolution: [0.5, 0.5],
                ..MapperConfig::default()
            },
            [400, 400],
            17.0,
        ),
        (
            "fine",
            MapperConfig {
                map_boundary: [800, 700],
                ground_resolution: [0.1, 0.1],
                ..MapperConfig::default()
            },
            [100, 100],
            9.0,
        ),
    ] {
        let mut m = TerrainMap::new(&cfg).unwrap();
        let pool: Vec<_> = (0..3)
            .map(|s| synthetic_prediction(7, img[1], img[0], s))
            .collect();
        let fps = sweep_footprints(
            &m.grid().extent(),
            60.0_f64.min(m.grid().extent().width() / 2.0),
            step,
            40,
        );
        for (i, fp) in fps.iter().enumerate() {
            m.update(&pool[i % 3], fp).unwrap();
        }
        let mut q = String::new();
        for (i, fp) in fps.iter().enumerate() {
            let b = m.cells_of(&Rect::new(
                fp.x0 + 3.3,
                fp.y0 + 1.7,
                fp.x1 - (i as f64 % 5.0),
                fp.y1,
            ));
            let s = m.footprint_stats(&b);
            q += &format!(
                "{} {} {} {}\n",
                s.cells,
                s.uncertainty.to_bits(),
                s.hits,
                s.unknown
            );
        }
        std::fs::create_dir_all(out.join(name)).unwrap();
        std::fs::write(out.join(name).join("queries.txt"), q).unwrap();
        m.export(&out.join(name), &ipp_core::Palette::potsdam())
            .unwrap();
    }
}
