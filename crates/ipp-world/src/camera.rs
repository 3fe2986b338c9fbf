//! The simulated nadir camera and its oracle over a [`World`].

use crate::World;
use image::{GrayImage, Luma, Rgb, RgbImage};
use ipp_core::{
    Camera, CameraConfig, Capture, ConfigError, CoreError, Pose, Rect, Sensor, SensorError,
};
use std::sync::Arc;

/// Renders what a nadir camera at a pose sees of a [`World`] (area sampling when
/// an image pixel covers at least one world pixel, bilinear when it covers less)
/// and the matching ground truth (nearest neighbour, so classes are never mixed).
#[derive(Debug, Clone)]
pub struct SimulatedCamera {
    world: Arc<World>,
    camera: Camera,
}

/// Source pixels `(index, weight)` that one target pixel averages along one axis.
type Taps = Vec<Vec<(u32, f32)>>;

impl SimulatedCamera {
    /// A camera flying over `world`; an invalid `config` is an error under the key
    /// `sensor`.
    pub fn new(world: Arc<World>, config: &CameraConfig) -> Result<Self, ConfigError> {
        Ok(Self {
            world,
            camera: Camera::new(config)?,
        })
    }

    /// The camera model: resolution, half angles and the footprint of a pose.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The world the camera renders and labels.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Footprint of `pose` in world pixels `[x0, x1, y0, y1]`, near-integers snapped
    /// so that a footprint on pixel borders (paper scale) samples exact pixels.
    fn footprint_px(&self, pose: &Pose) -> Result<(Rect, [f64; 4]), CoreError> {
        let fp = self.camera.checked_footprint(pose, &self.world.extent())?;
        let g = self.world.gsd();
        let snap = |v: f64| {
            let r = v.round();
            if (v - r).abs() < 1e-6 { r } else { v }
        };
        Ok((
            fp,
            [
                snap(fp.x0 / g),
                snap(fp.x1 / g),
                snap(fp.y0 / g),
                snap(fp.y1 / g),
            ],
        ))
    }

    /// The image at `pose`: sensor resolution, footprint and effective gsd.
    pub fn render(&self, pose: &Pose) -> Result<Capture, CoreError> {
        let (footprint, [x0, x1, y0, y1]) = self.footprint_px(pose)?;
        let [w, h] = self.camera.resolution();
        let (sx, sy) = ((x1 - x0) / w as f64, (y1 - y0) / h as f64);
        let src = self.world.rgb();
        let image = if sx >= 1.0 - 1e-9 && sy >= 1.0 - 1e-9 {
            let cols = area_taps(x0, sx, w, src.width());
            let rows = area_taps(y0, sy, h, src.height());
            RgbImage::from_fn(w as u32, h as u32, |i, j| {
                let mut acc = [0.0f32; 3];
                for &(r, wr) in &rows[j as usize] {
                    for &(c, wc) in &cols[i as usize] {
                        let p = src.get_pixel(c, r).0;
                        for k in 0..3 {
                            acc[k] += wr * wc * f32::from(p[k]);
                        }
                    }
                }
                Rgb(acc.map(|v| v.round().clamp(0.0, 255.0) as u8))
            })
        } else {
            RgbImage::from_fn(w as u32, h as u32, |i, j| {
                bilinear(
                    src,
                    x0 + (f64::from(i) + 0.5) * sx - 0.5,
                    y0 + (f64::from(j) + 0.5) * sy - 0.5,
                )
            })
        };
        Ok(Capture {
            pose: *pose,
            footprint,
            image,
            gsd: self.camera.gsd(pose.z),
        })
    }

    /// Ground-truth class indices at `pose`: the world label under each image
    /// pixel's centre.
    pub fn render_label(&self, pose: &Pose) -> Result<GrayImage, CoreError> {
        let (_, [x0, x1, y0, y1]) = self.footprint_px(pose)?;
        let [w, h] = self.camera.resolution();
        let (sx, sy) = ((x1 - x0) / w as f64, (y1 - y0) / h as f64);
        let labels = self.world.labels();
        let pick = |o: f64, s: f64, i: u32, n: u32| {
            ((o + (f64::from(i) + 0.5) * s).floor().max(0.0) as u32).min(n - 1)
        };
        Ok(GrayImage::from_fn(w as u32, h as u32, |i, j| {
            Luma([labels
                .get_pixel(
                    pick(x0, sx, i, labels.width()),
                    pick(y0, sy, j, labels.height()),
                )
                .0[0]])
        }))
    }
}

/// Box-filter weights: target pixel `i` covers `[o + i s, o + (i+1) s)` source
/// pixels; each source pixel is weighted by its overlap, normalised to 1.
fn area_taps(o: f64, s: f64, n: usize, src_len: u32) -> Taps {
    (0..n)
        .map(|i| {
            let (a, b) = (o + i as f64 * s, o + (i + 1) as f64 * s);
            let first = a.floor().max(0.0) as u32;
            let last = (b.ceil() as u32).clamp(first + 1, src_len);
            let mut taps: Vec<(u32, f32)> = (first..last)
                .map(|k| {
                    let overlap = (b.min(f64::from(k + 1)) - a.max(f64::from(k))).max(0.0);
                    (k, overlap as f32)
                })
                .filter(|t| t.1 > 1e-6)
                .collect();
            let total: f32 = taps.iter().map(|t| t.1).sum();
            if taps.is_empty() || total <= 0.0 {
                return vec![(first.min(src_len - 1), 1.0)];
            }
            for t in &mut taps {
                t.1 /= total;
            }
            taps
        })
        .collect()
}

/// Bilinear sample at continuous pixel coordinates (pixel centres at integers),
/// clamped at the border.
fn bilinear(src: &RgbImage, u: f64, v: f64) -> Rgb<u8> {
    let (w, h) = (src.width() - 1, src.height() - 1);
    let u = u.clamp(0.0, f64::from(w));
    let v = v.clamp(0.0, f64::from(h));
    let (c0, r0) = (u.floor() as u32, v.floor() as u32);
    let (c1, r1) = ((c0 + 1).min(w), (r0 + 1).min(h));
    let (fu, fv) = ((u - f64::from(c0)) as f32, (v - f64::from(r0)) as f32);
    let px = |c, r| src.get_pixel(c, r).0.map(f32::from);
    let (a, b, c, d) = (px(c0, r0), px(c1, r0), px(c0, r1), px(c1, r1));
    Rgb(std::array::from_fn(|k| {
        let top = a[k] + (b[k] - a[k]) * fu;
        let bottom = c[k] + (d[k] - c[k]) * fu;
        (top + (bottom - top) * fv).round().clamp(0.0, 255.0) as u8
    }))
}

impl Sensor for SimulatedCamera {
    fn capture(&mut self, pose: &Pose) -> Result<Capture, SensorError> {
        Ok(self.render(pose)?)
    }

    fn label(&mut self, pose: &Pose) -> Result<Option<GrayImage>, SensorError> {
        Ok(Some(self.render_label(pose)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::imageops;
    use ipp_core::Palette;
    use proptest::prelude::*;

    /// A world whose pixels are all distinct, so any off-by-one shows.
    fn world(w: u32, h: u32, gsd: f64) -> Arc<World> {
        let rgb = RgbImage::from_fn(w, h, |x, y| {
            Rgb([
                (x % 251) as u8,
                (y % 241) as u8,
                ((x * 7 + y * 3) % 256) as u8,
            ])
        });
        let labels = GrayImage::from_fn(w, h, |x, y| Luma([((x / 3 + y / 5) % 7) as u8]));
        Arc::new(World::new(rgb, labels, gsd, Palette::potsdam()).unwrap())
    }

    #[test]
    fn paper_scale_capture_is_the_crop() {
        let w = world(900, 700, 0.15);
        let mut cam = SimulatedCamera::new(w.clone(), &CameraConfig::default()).unwrap();
        for (px, py) in [(30.0, 30.0), (75.15, 44.55), (105.0, 75.0)] {
            let pose = Pose::new(px, py, 30.0);
            let cap = cam.capture(&pose).unwrap();
            let (c0, r0) = (
                ((px - 30.0) / 0.15).round() as u32,
                ((py - 30.0) / 0.15).round() as u32,
            );
            let crop = imageops::crop_imm(w.rgb(), c0, r0, 400, 400).to_image();
            assert_eq!(cap.image, crop, "pose {pose}");
            let lcrop = imageops::crop_imm(w.labels(), c0, r0, 400, 400).to_image();
            assert_eq!(cam.label(&pose).unwrap().unwrap(), lcrop);
            assert!((cap.gsd[0] - 0.15).abs() < 1e-12);
        }
    }

    #[test]
    fn downsampling_averages_blocks_and_labels_take_the_centre() {
        // 2x2 blocks per image pixel: gsd 0.15, 20 px image of a 6 m footprint at z=3.
        let w = world(100, 100, 0.15);
        let cfg = CameraConfig {
            resolution: [20, 20],
            angle: [45.0, 45.0],
            ..CameraConfig::default()
        };
        let cam = SimulatedCamera::new(w.clone(), &cfg).unwrap();
        let cap = cam.render(&Pose::new(3.0, 3.0, 3.0)).unwrap();
        let src = w.rgb();
        for (i, j) in [(0u32, 0u32), (7, 3), (19, 19)] {
            for k in 0..3 {
                let sum: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                    .iter()
                    .map(|(dx, dy)| u32::from(src.get_pixel(2 * i + dx, 2 * j + dy)[k]))
                    .sum();
                let mean = (f64::from(sum) / 4.0).round() as u8;
                assert!(cap.image.get_pixel(i, j)[k].abs_diff(mean) <= 1);
            }
        }
        let lab = cam.render_label(&Pose::new(3.0, 3.0, 3.0)).unwrap();
        assert_eq!(lab.get_pixel(7, 3)[0], w.labels().get_pixel(15, 7)[0]);
    }

    #[test]
    fn upsampling_is_bilinear() {
        let rgb = RgbImage::from_fn(10, 10, |x, _| Rgb([x as u8 * 20, 0, 0]));
        let w = Arc::new(World::new(rgb, GrayImage::new(10, 10), 1.0, Palette::potsdam()).unwrap());
        // 4 m footprint at z = 2 imaged with 8 px: 0.5 world px per image px.
        let cfg = CameraConfig {
            resolution: [8, 8],
            angle: [45.0, 45.0],
            ..CameraConfig::default()
        };
        let cap = SimulatedCamera::new(w, &cfg)
            .unwrap()
            .render(&Pose::new(5.0, 5.0, 2.0))
            .unwrap();
        // Image pixel 3 centre at world x = 3 + 3.5 * 0.5 = 4.75 -> u = 4.25 -> 85.
        assert_eq!(cap.image.get_pixel(3, 0)[0], 85);
        assert_eq!(cap.image.get_pixel(4, 0)[0], 95);
    }

    #[test]
    fn footprint_outside_the_world_is_a_typed_error() {
        let mut cam =
            SimulatedCamera::new(world(400, 400, 0.15), &CameraConfig::default()).unwrap();
        let err = cam.capture(&Pose::new(29.0, 30.0, 30.0)).unwrap_err();
        assert!(matches!(
            err,
            SensorError::Geometry(CoreError::FootprintOutOfBounds { .. })
        ));
        assert!(cam.label(&Pose::new(30.0, 30.0, 31.0)).is_err());
    }

    proptest! {
        #[test]
        fn any_valid_pose_renders_at_sensor_resolution(x in 0.0f64..1.0, y in 0.0f64..1.0, z in 2.0f64..40.0) {
            let w = world(700, 600, 0.15);
            let cfg = CameraConfig { resolution: [32, 24], angle: [45.0, 30.0], ..CameraConfig::default() };
            let cam = SimulatedCamera::new(w.clone(), &cfg).unwrap();
            let area = cam.camera().valid_positions(&w.extent(), z, 0.0);
            prop_assume!(area.x1 > area.x0 && area.y1 > area.y0);
            let pose = Pose::new(area.x0 + x * area.width(), area.y0 + y * area.height(), z);
            let cap = cam.render(&pose).unwrap();
            prop_assert_eq!(cap.image.dimensions(), (32, 24));
            let lab = cam.render_label(&pose).unwrap();
            prop_assert!(lab.as_raw().iter().all(|&c| c < 7));
        }
    }
}
