//! Which pixels of an aerial image get a label, for the semi-supervised successor of the
//! active-learning system (Rückin et al., RA-L 2024, code `dmar-bonn/ipp-ssl`): a person
//! labels a few informative pixels per image (sparse human labels), and the network's own
//! most confident predictions become pseudo labels. The samplers see only arrays: an
//! image's class probabilities (`K x H x W`), its uncertainty (`H x W`, e.g. the BALD
//! mutual information) and a sampling mask of the pixels that may be chosen, checked
//! once as [`ImageScores`]; no deep-learning framework, no file I/O.
//!
//! - [`sample`]: one image's mask of `n` pixels by a [`SamplingMethodConfig`] (YAML
//!   `sampling_method: {name, pixel_share, kernel_size}`), from the end a
//!   [`Preference`] asks for: [`Preference::MostInformative`] for human labels (top
//!   impurity or uncertainty), [`Preference::LeastUncertain`] for pseudo labels (bottom).
//! - [`align_distribution`]: pseudo labels of a whole set of images whose classes follow
//!   prior frequencies.
//! - [`region_impurity`] and [`box_sum`]: the maps the samplers rank, for inspection.
//!
//! ```
//! use ipp_annotate::{ImageScores, Preference, SamplingMethodConfig, sample};
//! use ndarray::{Array2, Array3};
//! use rand::SeedableRng;
//!
//! # fn main() -> Result<(), ipp_annotate::AnnotateError> {
//! // Three classes in 8 x 8 blocks, so the impurity is high along the block edges.
//! let probs = Array3::from_shape_fn((3, 40, 40), |(c, r, col)| {
//!     ((c + r / 8 + col / 8) % 3) as f32
//! });
//! let uncertainty = Array2::from_shape_fn((40, 40), |(r, col)| (r * col) as f32 / 1600.0);
//! let mask = Array2::from_elem((40, 40), true);
//! let image = ImageScores::new(probs.view(), uncertainty.view(), mask.view())?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! // 5 % of 1600 pixels = the 80 most impure; 20 of them get a human label.
//! let config = SamplingMethodConfig::default(); // region_impurity_random
//! let human = sample(&config, &image, 20, Preference::MostInformative, &mut rng)?;
//! assert_eq!((human.chosen, human.candidates), (20, 80));
//! # Ok(())
//! # }
//! ```
//!
//! # Formulas
//! Pixels are numbered row-major, `i = row * W + col`; `m = floor(pixel_share * H * W)`.
//!
//! - Region impurity, kernel `k` (odd, 3 by default): the one-hot of the argmax over all
//!   `K` classes (class 0 included, ties to the lowest class); `n_c` its count of class
//!   `c` in the `k x k` window around the pixel with zero padding `k / 2` (at the edges
//!   only in-image pixels count); `p_c = n_c / sum_c n_c`; `RI = -sum_c p_c ln(p_c +
//!   1e-6)`.
//! - `random`: `n` pixels uniformly without replacement from the sampling mask.
//! - `region_impurity`: the `n` pixels of the sampling mask with the highest `RI` (for
//!   either preference, as the reference, which offers it for human labels only).
//! - `region_impurity_random` (the reference's human-label default): rank all `H W`
//!   pixels by `RI`, highest first for human labels and lowest first for pseudo labels,
//!   keep the first `m`, of those the ones in the sampling mask, and draw `n` of them.
//! - `uncertainty_random` (the pseudo-label default,
//!   [`SamplingMethodConfig::pseudo_labels`]): the same with the uncertainty.
//! - `region_uncertainty_random`: the same with the uncertainty summed over the `k x k`
//!   window (zero padding, unnormalised).
//! - `random_uncertainty`: `m` random pixels of the sampling mask, then the `n` of them
//!   with the highest (human) or lowest (pseudo) uncertainty.
//! - `distribution_alignment`: with `alpha = n / (H W)`, `total = images * H W` and prior
//!   class frequencies `f_c` (the ignore class's set to 0), the quota `N_c = floor(alpha
//!   total f_c)` and the threshold `tau_c`, the `N_c`-th smallest uncertainty among all
//!   pixels of all images predicted as `c` (-infinity for `N_c = 0`, +infinity when
//!   `N_c` exceeds them); every pixel of the sampling masks predicted as `c` with an
//!   uncertainty `<= tau_c` is labelled.
//!
//! # Tie order
//! Whenever pixels are ranked, a tie of the score goes to the lower row-major index, for
//! either end: the first `m` of a ranking are the same set whatever the sort does.
//! Pixels left to a random draw are listed in row-major order before drawing.
//!
//! # Differences from the reference
//! 1. The tie order above is documented and stable. The reference's quicksort `argsort`
//!    leaves ties arbitrary, and a 3 x 3 impurity has few distinct values, so there ties
//!    decide which pixels qualify.
//! 2. Randomness comes only from the caller's RNG (`&mut impl rand::Rng`, e.g. a seeded
//!    `rand_chacha::ChaCha8Rng`): the same seed gives the same mask. Draws without
//!    replacement use `rand::seq::index::sample`. The reference uses numpy's global RNG.
//! 3. When fewer than `n` pixels qualify (a small mask or share), all of them are taken
//!    ([`PixelSelection::chosen`] says how many) where the reference's
//!    `choice(replace=False)` raises. Likewise `m = 0` for human labels, and `n = 0` in
//!    `region_impurity` and `random_uncertainty`, choose nothing, where the reference's
//!    `sorted[-0:]` slice takes every pixel (of the image or of the random share); and
//!    `region_impurity` never takes a pixel outside the mask, where the reference fills
//!    up with them (their impurity set to -infinity).
//! 4. Membership in the sampling mask is a mask lookup: the reference compares every
//!    ranked pixel with every mask pixel (an 8000 x 160000 x 2 boolean temporary, about
//!    13 GB, for a 400 x 400 image). Here the samplers take time linear in the input,
//!    `O(K H W)` (a ranking is a selection, not a sort; the window sums are running sums
//!    along the rows, then the columns, so the kernel size does not matter), and
//!    `O(H W)` memory besides the input.
//! 5. NaN or infinite probabilities or uncertainties are an error naming the first bad
//!    index and the array's shape ([`AnnotateError::NonFinite`]), not silently ranked.
//!
//! Besides: the impurity and the window sums are computed in `f64` and stored as `f32`
//! (the reference convolves in `f32`); the distribution alignment takes the sampling
//! masks and the prior frequencies from the caller (the reference reads a validation
//! set and zeroes the ignore class's count before normalising: pass frequencies computed
//! that way to match it).

mod alignment;
mod config;
mod error;
mod impurity;
mod input;
mod sampler;

pub use alignment::{Alignment, ClassAlignment, align_distribution};
pub use config::{SamplingMethod, SamplingMethodConfig};
pub use error::AnnotateError;
pub use impurity::{box_sum, region_impurity};
pub use input::ImageScores;
pub use sampler::{PixelSelection, Preference, sample};
