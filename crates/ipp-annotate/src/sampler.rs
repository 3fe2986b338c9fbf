//! The six per-image samplers behind [`sample`]: each turns one image's scores into the
//! mask of the pixels that get a label. Pixels are handled by their row-major index
//! `row * W + col`; a ranking breaks score ties by that index, lower first.

use crate::config::{SamplingMethod, SamplingMethodConfig};
use crate::impurity::{box_sum_of_valid, impurity_of_valid};
use crate::{AnnotateError, ImageScores};
use ndarray::{Array2, ArrayView2};
use rand::Rng;
use std::cmp::Ordering;

/// Which end of a ranking a labeller wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Preference {
    /// Human labels: the most informative pixels (highest impurity or uncertainty), where
    /// a label teaches the network most.
    MostInformative,
    /// Pseudo labels: the least uncertain pixels (lowest impurity or uncertainty), where
    /// the network's own prediction is most likely right. `random` and `region_impurity`
    /// (highest first, as the reference) ignore it.
    LeastUncertain,
}

/// The chosen pixels of one image, and how many the sampler could choose from.
#[derive(Debug, Clone, PartialEq, Eq)]
#[must_use]
pub struct PixelSelection {
    /// `H x W`, true at each chosen pixel.
    pub mask: Array2<bool>,
    /// Pixels chosen: `min(n, candidates)`, so fewer than `n` when too few qualify.
    pub chosen: usize,
    /// Pixels the sampler's last step chose from: the sampling mask (`random`,
    /// `region_impurity`), the top or bottom share inside it (the three `*_random`
    /// rankings), or the random share (`random_uncertainty`).
    pub candidates: usize,
}

/// Chooses `n` pixels of `image` by `config`'s sampler (after [`SamplingMethodConfig::validate`]),
/// from the end `preference` asks for. Only the pixels of the image's sampling mask are
/// chosen, never more than `n`, and fewer when fewer qualify (see
/// [`PixelSelection::chosen`]); all randomness comes from `rng`, so a seeded RNG gives the
/// same mask. `region_impurity` always takes the highest impurity, as the reference
/// does; `distribution_alignment` works on a set of images
/// ([`AnnotateError::SetMethod`], see [`crate::align_distribution`]). Time `O(K H W)`,
/// memory `O(H W)`.
pub fn sample<R: Rng + ?Sized>(
    config: &SamplingMethodConfig,
    image: &ImageScores<'_>,
    n: usize,
    preference: Preference,
    rng: &mut R,
) -> Result<PixelSelection, AnnotateError> {
    config.validate()?;
    let (height, width) = image.dim();
    let share = share_of(config.pixel_share, height * width);
    let mask = image.sampling_mask();
    Ok(match config.name {
        SamplingMethod::Random => random(mask, n, rng),
        SamplingMethod::RegionImpurity => {
            let impurity = impurity_of_valid(image.probs(), config.kernel_size);
            region_impurity(impurity.view(), mask, n)
        }
        SamplingMethod::RegionImpurityRandom => {
            let impurity = impurity_of_valid(image.probs(), config.kernel_size);
            share_then_random(impurity.view(), mask, n, share, preference, rng)
        }
        SamplingMethod::UncertaintyRandom => {
            share_then_random(image.uncertainty(), mask, n, share, preference, rng)
        }
        SamplingMethod::RegionUncertaintyRandom => {
            let summed = box_sum_of_valid(image.uncertainty(), config.kernel_size);
            share_then_random(summed.view(), mask, n, share, preference, rng)
        }
        SamplingMethod::RandomUncertainty => {
            random_then_ranked(image.uncertainty(), mask, n, share, preference, rng)
        }
        SamplingMethod::DistributionAlignment => return Err(AnnotateError::SetMethod),
    })
}

/// `random`: `n` pixels drawn uniformly without replacement from the sampling mask.
fn random<R: Rng + ?Sized>(mask: ArrayView2<'_, bool>, n: usize, rng: &mut R) -> PixelSelection {
    let pool = mask_pixels(mask);
    let chosen = draw(&pool, n, rng);
    selection(mask.dim(), &chosen, pool.len())
}

/// `region_impurity`: the `n` pixels of the sampling mask with the highest impurity.
fn region_impurity(
    impurity: ArrayView2<'_, f32>,
    mask: ArrayView2<'_, bool>,
    n: usize,
) -> PixelSelection {
    let scores = flat(impurity);
    let pool = mask_pixels(mask);
    let candidates = pool.len();
    let chosen = best(pool, n, &scores, Preference::MostInformative);
    selection(mask.dim(), &chosen, candidates)
}

/// The three `*_random` samplers: rank every pixel of the image by `scores`, keep the
/// first `share`, of those the ones in the sampling mask, and draw `n` of them.
fn share_then_random<R: Rng + ?Sized>(
    scores: ArrayView2<'_, f32>,
    mask: ArrayView2<'_, bool>,
    n: usize,
    share: usize,
    preference: Preference,
    rng: &mut R,
) -> PixelSelection {
    let flat_scores = flat(scores);
    let mut in_share = vec![false; flat_scores.len()];
    for pixel in best(
        (0..flat_scores.len()).collect(),
        share,
        &flat_scores,
        preference,
    ) {
        in_share[pixel] = true;
    }
    // Row-major order, so the draw does not depend on how the ranking was found.
    let pool: Vec<usize> = mask
        .iter()
        .zip(&in_share)
        .enumerate()
        .filter_map(|(pixel, (&allowed, &kept))| (allowed && kept).then_some(pixel))
        .collect();
    let chosen = draw(&pool, n, rng);
    selection(mask.dim(), &chosen, pool.len())
}

/// `random_uncertainty`: draw `share` pixels from the sampling mask, then keep the `n`
/// of them that `preference` ranks first by `scores`.
fn random_then_ranked<R: Rng + ?Sized>(
    scores: ArrayView2<'_, f32>,
    mask: ArrayView2<'_, bool>,
    n: usize,
    share: usize,
    preference: Preference,
    rng: &mut R,
) -> PixelSelection {
    let subset = draw(&mask_pixels(mask), share, rng);
    let candidates = subset.len();
    let chosen = best(subset, n, &flat(scores), preference);
    selection(mask.dim(), &chosen, candidates)
}

/// `m = floor(pixel_share * pixels)`, the reference's `int(pixel_share * H * W)`.
fn share_of(pixel_share: f64, pixels: usize) -> usize {
    (pixel_share * pixels as f64).floor() as usize
}

/// `map`'s values in row-major order, whatever its memory layout.
fn flat(map: ArrayView2<'_, f32>) -> Vec<f32> {
    map.iter().copied().collect()
}

/// The row-major indices of the mask's true pixels, in increasing order.
fn mask_pixels(mask: ArrayView2<'_, bool>) -> Vec<usize> {
    mask.iter()
        .enumerate()
        .filter_map(|(pixel, &allowed)| allowed.then_some(pixel))
        .collect()
}

/// `min(amount, pool.len())` entries of `pool` drawn uniformly without replacement.
pub(crate) fn draw<R: Rng + ?Sized>(pool: &[usize], amount: usize, rng: &mut R) -> Vec<usize> {
    let amount = amount.min(pool.len());
    rand::seq::index::sample(rng, pool.len(), amount)
        .into_iter()
        .map(|i| pool[i])
        .collect()
}

/// The `count` pixels of `pool` that `preference` ranks first by `scores` (finite),
/// ties to the lower index; all of `pool` when it is no larger. `O(len)` (a selection).
fn best(mut pool: Vec<usize>, count: usize, scores: &[f32], preference: Preference) -> Vec<usize> {
    if count < pool.len() {
        if count == 0 {
            return Vec::new();
        }
        pool.select_nth_unstable_by(count - 1, |&a, &b| {
            let by_score = scores[a].partial_cmp(&scores[b]).unwrap_or(Ordering::Equal);
            let by_preference = match preference {
                Preference::MostInformative => by_score.reverse(),
                Preference::LeastUncertain => by_score,
            };
            by_preference.then(a.cmp(&b))
        });
        pool.truncate(count);
    }
    pool
}

/// The selection of `chosen` (row-major indices) in an image of `(height, width)`.
fn selection(
    (height, width): (usize, usize),
    chosen: &[usize],
    candidates: usize,
) -> PixelSelection {
    let mut mask = Array2::from_elem((height, width), false);
    for &pixel in chosen {
        mask[(pixel / width, pixel % width)] = true;
    }
    PixelSelection {
        mask,
        chosen: chosen.len(),
        candidates,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::impurity::tests::one_hot;
    use crate::input::tests::Image;
    use crate::{box_sum, region_impurity as impurity_map};
    use ndarray::{Array3, array};
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeSet;

    impl Image {
        /// A `height x width` image of `classes` random labels, uncertainties on a
        /// grid of 4 values (so ties occur) and a mask of density about `density`.
        fn random(height: usize, width: usize, classes: usize, density: f64, seed: u64) -> Self {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let labels = Array2::from_shape_fn((height, width), |_| rng.random_range(0..classes));
            let uncertainty =
                Array2::from_shape_fn((height, width), |_| rng.random_range(0..4) as f32 * 0.25);
            let mask = Array2::from_shape_fn((height, width), |_| rng.random_bool(density));
            Self {
                probs: one_hot(&labels, classes),
                uncertainty,
                mask,
            }
        }
    }

    fn config(name: SamplingMethod, pixel_share: f64, kernel_size: usize) -> SamplingMethodConfig {
        SamplingMethodConfig {
            name,
            pixel_share,
            kernel_size,
        }
    }

    fn run(
        image: &Image,
        config: &SamplingMethodConfig,
        n: usize,
        preference: Preference,
        seed: u64,
    ) -> PixelSelection {
        sample(
            config,
            &image.scores(),
            n,
            preference,
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
        .unwrap()
    }

    fn pixels(mask: &Array2<bool>) -> BTreeSet<usize> {
        mask.iter()
            .enumerate()
            .filter_map(|(i, &m)| m.then_some(i))
            .collect()
    }

    /// `pool` sorted as the crate docs rank (full sort, independent of `best`).
    fn ranked(mut pool: Vec<usize>, scores: &Array2<f32>, preference: Preference) -> Vec<usize> {
        let flat: Vec<f32> = scores.iter().copied().collect();
        pool.sort_by(|&a, &b| {
            let order = match preference {
                Preference::MostInformative => flat[b].partial_cmp(&flat[a]),
                Preference::LeastUncertain => flat[a].partial_cmp(&flat[b]),
            };
            order.unwrap().then(a.cmp(&b))
        });
        pool
    }

    /// The scores a share-based sampler ranks by.
    fn scores_of(image: &Image, config: &SamplingMethodConfig) -> Array2<f32> {
        match config.name {
            SamplingMethod::RegionImpurity | SamplingMethod::RegionImpurityRandom => {
                impurity_map(image.probs.view(), config.kernel_size).unwrap()
            }
            SamplingMethod::RegionUncertaintyRandom => {
                box_sum(image.uncertainty.view(), config.kernel_size).unwrap()
            }
            _ => image.uncertainty.clone(),
        }
    }

    const SHARE_BASED: [SamplingMethod; 3] = [
        SamplingMethod::RegionImpurityRandom,
        SamplingMethod::UncertaintyRandom,
        SamplingMethod::RegionUncertaintyRandom,
    ];

    const PREFERENCES: [Preference; 2] = [Preference::MostInformative, Preference::LeastUncertain];

    proptest! {
        #[test]
        fn random_takes_min_of_n_and_the_mask(
            h in 1usize..9, w in 1usize..9, density in 0.0f64..1.0, n in 0usize..40, seed in 0u64..1000,
        ) {
            let image = Image::random(h, w, 2, density, seed);
            let allowed = pixels(&image.mask);
            let got = run(&image, &config(SamplingMethod::Random, 0.05, 3), n, Preference::MostInformative, seed);
            prop_assert_eq!(got.chosen, n.min(allowed.len()));
            prop_assert_eq!(got.candidates, allowed.len());
            prop_assert_eq!(pixels(&got.mask).len(), got.chosen);
            prop_assert!(pixels(&got.mask).is_subset(&allowed));
        }

        #[test]
        fn region_impurity_takes_the_highest_in_the_mask(
            h in 1usize..9, w in 1usize..9, classes in 1usize..4, density in 0.0f64..1.0,
            n in 0usize..40, k in prop::sample::select(vec![1usize, 3, 5]), seed in 0u64..1000,
        ) {
            let image = Image::random(h, w, classes, density, seed);
            let cfg = config(SamplingMethod::RegionImpurity, 0.05, k);
            let pool: Vec<usize> = pixels(&image.mask).into_iter().collect();
            let mut expected = ranked(pool, &scores_of(&image, &cfg), Preference::MostInformative);
            expected.truncate(n);
            let got = run(&image, &cfg, n, Preference::MostInformative, seed);
            prop_assert_eq!(pixels(&got.mask), expected.iter().copied().collect::<BTreeSet<_>>());
            prop_assert_eq!(got.chosen, expected.len());
        }

        #[test]
        fn share_based_samplers_stay_in_the_share_and_the_mask(
            h in 1usize..10, w in 1usize..10, classes in 1usize..4, density in 0.0f64..1.0,
            n in 0usize..40, share in 0.01f64..=1.0, k in prop::sample::select(vec![1usize, 3, 5]),
            method in prop::sample::select(SHARE_BASED.to_vec()),
            preference in prop::sample::select(PREFERENCES.to_vec()), seed in 0u64..1000,
        ) {
            let image = Image::random(h, w, classes, density, seed);
            let cfg = config(method, share, k);
            let m = (share * (h * w) as f64).floor() as usize;
            let mut in_share = ranked((0..h * w).collect(), &scores_of(&image, &cfg), preference);
            in_share.truncate(m);
            let allowed = pixels(&image.mask);
            let qualified: BTreeSet<usize> = in_share.into_iter().filter(|p| allowed.contains(p)).collect();
            let got = run(&image, &cfg, n, preference, seed);
            prop_assert_eq!(got.candidates, qualified.len());
            prop_assert_eq!(got.chosen, n.min(qualified.len()));
            prop_assert_eq!(pixels(&got.mask).len(), got.chosen);
            prop_assert!(pixels(&got.mask).is_subset(&qualified));
        }

        #[test]
        fn random_uncertainty_ranks_its_random_subset(
            h in 1usize..10, w in 1usize..10, density in 0.0f64..1.0, n in 0usize..40,
            share in 0.01f64..=1.0, preference in prop::sample::select(PREFERENCES.to_vec()),
            seed in 0u64..1000,
        ) {
            let image = Image::random(h, w, 2, density, seed);
            let cfg = config(SamplingMethod::RandomUncertainty, share, 3);
            let m = (share * (h * w) as f64).floor() as usize;
            // The same draw from a twin of the sampler's RNG.
            let pool: Vec<usize> = pixels(&image.mask).into_iter().collect();
            let subset = draw(&pool, m, &mut ChaCha8Rng::seed_from_u64(seed));
            let mut expected = ranked(subset.clone(), &image.uncertainty, preference);
            expected.truncate(n);
            let got = run(&image, &cfg, n, preference, seed);
            prop_assert_eq!(got.candidates, m.min(pool.len()));
            prop_assert_eq!(got.chosen, n.min(subset.len()));
            prop_assert_eq!(pixels(&got.mask), expected.into_iter().collect::<BTreeSet<_>>());
        }
    }

    #[test]
    fn region_impurity_breaks_ties_by_the_lower_index() {
        // k = 3 impurity: pixels 0 and 5 see one of each class (ln 2); pixels 1-4 see
        // two of one class and one of the other, a tie.
        let labels = array![[0, 1, 0, 0, 1, 0]];
        let mut image = Image {
            probs: one_hot(&labels, 2),
            uncertainty: Array2::zeros((1, 6)),
            mask: Array2::from_elem((1, 6), true),
        };
        let cfg = config(SamplingMethod::RegionImpurity, 0.05, 3);
        let got = run(&image, &cfg, 3, Preference::MostInformative, 0);
        assert_eq!(got.mask, array![[true, true, false, false, false, true]]);
        // Outside the mask a pixel is never chosen: the tie goes to the next index.
        image.mask[(0, 1)] = false;
        let got = run(&image, &cfg, 3, Preference::MostInformative, 0);
        assert_eq!(got.mask, array![[true, false, true, false, false, true]]);
        // As the reference, region_impurity ranks the highest first for either end.
        assert_eq!(run(&image, &cfg, 3, Preference::LeastUncertain, 0), got);
        // n beyond the mask: all of it.
        let all = run(&image, &cfg, 10, Preference::MostInformative, 0);
        assert_eq!((all.chosen, all.candidates), (5, 5));
    }

    #[test]
    fn share_ties_at_the_cut_go_to_the_lower_index() {
        // Every uncertainty equal: the share is the first m pixels in row-major order
        // for either end.
        let image = Image {
            probs: Array3::from_elem((2, 4, 5), 0.5),
            uncertainty: Array2::from_elem((4, 5), 0.3),
            mask: Array2::from_elem((4, 5), true),
        };
        for preference in PREFERENCES {
            let got = run(
                &image,
                &config(SamplingMethod::UncertaintyRandom, 0.25, 3),
                10,
                preference,
                7,
            );
            assert_eq!(pixels(&got.mask), (0..5).collect());
        }
    }

    #[test]
    fn the_two_ends_pick_opposite_pixels() {
        // Uncertainty grows with the pixel index; the left half is one class, the right
        // half a checkerboard of two.
        let (h, w) = (10, 10);
        let uncertainty = Array2::from_shape_fn((h, w), |(r, c)| (r * w + c) as f32);
        let labels = Array2::from_shape_fn((h, w), |(r, c)| if c < 5 { 0 } else { (r + c) % 2 });
        let image = Image {
            probs: one_hot(&labels, 2),
            uncertainty,
            mask: Array2::from_elem((h, w), true),
        };
        let top: BTreeSet<usize> = (90..100).collect();
        let bottom: BTreeSet<usize> = (0..10).collect();
        for method in [
            SamplingMethod::UncertaintyRandom,
            SamplingMethod::RandomUncertainty,
        ] {
            let share = if method == SamplingMethod::UncertaintyRandom {
                0.1
            } else {
                1.0
            };
            let cfg = config(method, share, 3);
            let human = run(&image, &cfg, 5, Preference::MostInformative, 3);
            let pseudo = run(&image, &cfg, 5, Preference::LeastUncertain, 3);
            assert!(pixels(&human.mask).is_subset(&top), "{method:?}");
            assert!(pixels(&pseudo.mask).is_subset(&bottom), "{method:?}");
            assert_eq!((human.chosen, pseudo.chosen), (5, 5));
        }
        // random_uncertainty with the whole image as its subset: exactly the ends.
        let cfg = config(SamplingMethod::RandomUncertainty, 1.0, 3);
        assert_eq!(
            pixels(&run(&image, &cfg, 3, Preference::MostInformative, 1).mask),
            (97..100).collect()
        );
        assert_eq!(
            pixels(&run(&image, &cfg, 3, Preference::LeastUncertain, 1).mask),
            (0..3).collect()
        );
        // Region impurity: the checkerboard (columns 6..) for human labels, the pure
        // half (columns ..4) for pseudo labels.
        let cfg = config(SamplingMethod::RegionImpurityRandom, 0.3, 3);
        let column = |p: &usize| p % w;
        let human = run(&image, &cfg, 8, Preference::MostInformative, 5);
        let pseudo = run(&image, &cfg, 8, Preference::LeastUncertain, 5);
        assert!(
            pixels(&human.mask).iter().all(|p| column(p) >= 5),
            "{:?}",
            human.mask
        );
        assert!(
            pixels(&pseudo.mask).iter().all(|p| column(p) < 4),
            "{:?}",
            pseudo.mask
        );
    }

    #[test]
    fn a_seed_fixes_the_mask_and_another_seed_changes_it() {
        let image = Image::random(20, 20, 3, 0.9, 11);
        for method in [
            SamplingMethod::Random,
            SamplingMethod::RegionImpurityRandom,
            SamplingMethod::UncertaintyRandom,
            SamplingMethod::RegionUncertaintyRandom,
            SamplingMethod::RandomUncertainty,
        ] {
            let cfg = config(method, 0.5, 3);
            for preference in PREFERENCES {
                let first = run(&image, &cfg, 10, preference, 1);
                assert_eq!(first, run(&image, &cfg, 10, preference, 1), "{method:?}");
                assert_ne!(
                    first.mask,
                    run(&image, &cfg, 10, preference, 2).mask,
                    "{method:?}"
                );
                assert_eq!(first.chosen, 10);
            }
        }
    }

    #[test]
    fn too_small_a_share_or_mask_gives_fewer_pixels() {
        let image = Image::random(4, 4, 2, 1.0, 0);
        // floor(0.05 * 16) = 0: nothing qualifies (the reference's `[-0:]` slice would
        // take every pixel).
        for method in SHARE_BASED
            .into_iter()
            .chain([SamplingMethod::RandomUncertainty])
        {
            let got = run(
                &image,
                &config(method, 0.05, 3),
                5,
                Preference::MostInformative,
                0,
            );
            assert_eq!((got.chosen, got.candidates), (0, 0), "{method:?}");
            assert!(!got.mask.iter().any(|&m| m));
        }
        let got = run(
            &image,
            &config(SamplingMethod::UncertaintyRandom, 0.25, 3),
            5,
            Preference::MostInformative,
            0,
        );
        assert_eq!((got.chosen, got.candidates), (4, 4));
        let none = Image {
            mask: Array2::from_elem((4, 4), false),
            ..image
        };
        for method in [SamplingMethod::Random, SamplingMethod::RegionImpurity] {
            let got = run(
                &none,
                &config(method, 1.0, 3),
                5,
                Preference::MostInformative,
                0,
            );
            assert_eq!((got.chosen, got.candidates), (0, 0));
        }
    }

    #[test]
    fn bad_configs_and_the_set_method_are_errors() {
        let image = Image::random(3, 3, 2, 1.0, 0);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let scores = image.scores();
        let err = sample(
            &config(SamplingMethod::Random, 0.0, 3),
            &scores,
            1,
            Preference::MostInformative,
            &mut rng,
        )
        .unwrap_err();
        assert!(matches!(err, AnnotateError::Config(e) if e.key == "pixel_share"));
        let err = sample(
            &config(SamplingMethod::RegionImpurity, 0.5, 2),
            &scores,
            1,
            Preference::MostInformative,
            &mut rng,
        )
        .unwrap_err();
        assert!(matches!(err, AnnotateError::Config(e) if e.key == "kernel_size"));
        let err = sample(
            &config(SamplingMethod::DistributionAlignment, 0.5, 3),
            &scores,
            1,
            Preference::LeastUncertain,
            &mut rng,
        )
        .unwrap_err();
        assert_eq!(err, AnnotateError::SetMethod);
    }

    #[test]
    fn the_reference_image_size_gets_its_1000_pixels_from_every_sampler() {
        let (h, w, k) = (400, 400, 7);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let image = Image {
            probs: Array3::from_shape_fn((k, h, w), |_| rng.random::<f32>()),
            uncertainty: Array2::from_shape_fn((h, w), |_| rng.random::<f32>()),
            mask: Array2::from_elem((h, w), true),
        };
        for method in [
            SamplingMethod::Random,
            SamplingMethod::RegionImpurity,
            SamplingMethod::RegionImpurityRandom,
            SamplingMethod::UncertaintyRandom,
            SamplingMethod::RegionUncertaintyRandom,
            SamplingMethod::RandomUncertainty,
        ] {
            let got = run(
                &image,
                &config(method, 0.05, 3),
                1000,
                Preference::MostInformative,
                0,
            );
            assert_eq!(got.chosen, 1000, "{method:?}");
            assert_eq!(got.mask.iter().filter(|&&m| m).count(), 1000, "{method:?}");
        }
    }
}
