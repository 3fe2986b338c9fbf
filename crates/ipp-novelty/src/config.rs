//! `planner.score_fn`: the T-RO score function's keys (`name`, `mode`, `params.knn_number`,
//! `params.distance_based`) and ours (`index`).

use ipp_core::config_error::{at_least, ensure};
use ipp_core::{ConfigError, WithinSection};
use serde::{Deserialize, Serialize};

/// The pairwise value between a query and a bank vector (T-RO `score_fn.name`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreName {
    /// `1 - q.b / (|q| |b|)`.
    #[default]
    CosineDistance,
    /// `q.b / (|q| |b|)`.
    CosineSimilarity,
    /// `|q - b|`.
    EuclideanDistance,
}

impl ScoreName {
    /// The smallest score the name can give (a map of scores needs its range): 0 for
    /// the distances, -1 for the cosine similarity.
    #[must_use]
    pub fn lowest_score(self) -> f32 {
        match self {
            Self::CosineSimilarity => -1.0,
            Self::CosineDistance | Self::EuclideanDistance => 0.0,
        }
    }
}

/// How a query's values against the whole bank become one score (T-RO `score_fn.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreMode {
    /// Mean of the `k` nearest values (smallest, or largest when `distance_based` is false).
    #[default]
    Density,
    /// Largest value over the bank.
    Maximum,
    /// Mean value over the bank.
    Mean,
}

/// T-RO `score_fn.params`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreParams {
    /// Neighbours of the density mode (capped at bank size - 1, see [`crate::NoveltyScorer`]).
    pub knn_number: usize,
    /// Density keeps the `k` smallest values when true (the value is a distance), the `k`
    /// largest when false (a similarity).
    pub distance_based: bool,
}

impl Default for ScoreParams {
    fn default() -> Self {
        Self {
            knn_number: 20,
            distance_based: true,
        }
    }
}

impl ScoreParams {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least("knn_number", self.knn_number, 1)
    }
}

/// How the nearest neighbours of the density mode are found (ours; the T-RO code is exact).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IndexConfig {
    /// Every bank vector is compared: chunked matrix product with a streaming top-k.
    #[default]
    Exact,
    /// An HNSW graph (usearch) over the unit bank vectors: far faster per query, a build
    /// cost per bank, and a recall below 1 (`ipp bench novelty` measures both).
    Approximate(ApproximateConfig),
    /// The bank split into lists by k-means; each query is scored exactly against the
    /// rows of its `probes` nearest lists only: a build of seconds, a recall below 1.
    InvertedFile(InvertedFileConfig),
}

/// Parameters of the inverted-file index.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InvertedFileConfig {
    /// Lists (k-means centroids) the bank is split into; 0: the square root of the bank's
    /// size (791 lists of about 790 rows at paper scale).
    pub lists: usize,
    /// Lists searched per query: recall and time both grow with it.
    pub probes: usize,
}

impl Default for InvertedFileConfig {
    /// The setting docs/PERFORMANCE.md measures at paper scale.
    fn default() -> Self {
        Self {
            lists: 0,
            probes: 16,
        }
    }
}

impl InvertedFileConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least("probes", self.probes, 1)
    }

    /// The lists a bank of `n > 0` rows is split into: `lists`, or `round(sqrt(n))`
    /// for 0, at most `n`.
    #[must_use]
    pub fn lists_for(&self, n: usize) -> usize {
        let lists = if self.lists == 0 {
            (n as f64).sqrt().round() as usize
        } else {
            self.lists
        };
        lists.clamp(1, n.max(1))
    }
}

/// Parameters of the HNSW index (usearch's names).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ApproximateConfig {
    /// Graph edges per node (HNSW `M`): more = higher recall, more memory and build time.
    pub connectivity: usize,
    /// Candidate list size while inserting (HNSW `ef_construction`).
    pub expansion_add: usize,
    /// Candidate list size while searching (HNSW `ef`); raised to `knn_number` if smaller.
    pub expansion_search: usize,
    /// Scalar type the index stores the vectors in: bf16 halves the memory of f32 and
    /// uses the CPU's bf16 dot products where it has them.
    pub quantization: Quantization,
}

/// Storage type of the approximate index's vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantization {
    /// 4 bytes per value, exact.
    F32,
    /// 2 bytes per value, 8 significant bits (the default).
    Bf16,
    /// 2 bytes per value, 11 significant bits.
    F16,
    /// 1 byte per value, the coarsest.
    I8,
}

impl Default for ApproximateConfig {
    /// The middle row of docs/PERFORMANCE.md's measured trade-off (recall@20 0.87 on
    /// clustered features, 62,500 vectors).
    fn default() -> Self {
        Self {
            connectivity: 16,
            expansion_add: 64,
            expansion_search: 48,
            quantization: Quantization::Bf16,
        }
    }
}

impl ApproximateConfig {
    /// Checks every value; keys are relative to the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least("connectivity", self.connectivity, 2)?;
        at_least("expansion_add", self.expansion_add, 1)?;
        at_least("expansion_search", self.expansion_search, 1)
    }
}

/// T-RO `planner.score_fn`, plus our `index`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreFnConfig {
    /// The pairwise value (`cosine_distance` by default).
    pub name: ScoreName,
    /// How the values against the bank become one score (`density` by default).
    pub mode: ScoreMode,
    /// The density mode's neighbours and direction.
    pub params: ScoreParams,
    /// How the density mode's neighbours are found (`exact` by default).
    pub index: IndexConfig,
}

impl ScoreFnConfig {
    /// Checks every value. Keys are relative to the section (`params.knn_number`), as every
    /// `validate` of the workspace; [`crate::NoveltyScorer::new`] reports them under
    /// `planner.score_fn`, where the T-RO config has this section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.params.validate().within("params")?;
        let index = match &self.index {
            IndexConfig::Exact => return Ok(()),
            IndexConfig::Approximate(a) => {
                a.validate().within("index.approximate")?;
                "approximate"
            }
            IndexConfig::InvertedFile(f) => {
                f.validate().within("index.inverted_file")?;
                "inverted_file"
            }
        };
        ensure(
            self.mode == ScoreMode::Density,
            "index",
            index,
            "the approximate indexes serve only mode density (maximum and mean need every bank vector)",
        )?;
        ensure(
            self.name != ScoreName::EuclideanDistance,
            "index",
            index,
            "the approximate indexes serve only the cosine names",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_t_ro_ones() {
        let c = ScoreFnConfig::default();
        assert_eq!(c.name, ScoreName::CosineDistance);
        assert_eq!(c.mode, ScoreMode::Density);
        assert_eq!(c.params.knn_number, 20);
        assert!(c.params.distance_based);
        assert_eq!(c.index, IndexConfig::Exact);
        assert!(c.validate().is_ok());
    }

    #[test]
    fn the_lowest_score_bounds_an_opposite_vector() {
        let mut bank = crate::FeatureBank::new(2);
        bank.push_rows(ndarray::arr2(&[[1.0f32, 0.0]]).view())
            .unwrap();
        for name in [
            ScoreName::CosineSimilarity,
            ScoreName::CosineDistance,
            ScoreName::EuclideanDistance,
        ] {
            let cfg = ScoreFnConfig {
                name,
                mode: ScoreMode::Maximum,
                ..ScoreFnConfig::default()
            };
            let scorer = crate::NoveltyScorer::new(&cfg, bank.clone()).unwrap();
            let score = scorer
                .score(ndarray::arr2(&[[-1.0f32, 0.0]]).view())
                .unwrap()[0];
            assert!(score >= name.lowest_score(), "{name:?}: {score}");
        }
        assert_eq!(ScoreName::CosineSimilarity.lowest_score(), -1.0);
    }

    #[test]
    fn parses_the_t_ro_keys_and_rejects_unknown_ones() {
        let c: ScoreFnConfig = serde_yaml_ng::from_str(
            "name: euclidean_distance\nmode: maximum\nparams: {knn_number: 5, distance_based: false}\n",
        )
        .unwrap();
        assert_eq!(c.name, ScoreName::EuclideanDistance);
        assert_eq!(c.mode, ScoreMode::Maximum);
        assert_eq!(c.params.knn_number, 5);
        assert!(!c.params.distance_based);
        let c: ScoreFnConfig =
            serde_yaml_ng::from_str("index: !approximate {connectivity: 8}\n").unwrap();
        assert_eq!(
            c.index,
            IndexConfig::Approximate(ApproximateConfig {
                connectivity: 8,
                ..ApproximateConfig::default()
            })
        );
        let c: ScoreFnConfig =
            serde_yaml_ng::from_str("index: !inverted_file {probes: 4}\n").unwrap();
        assert_eq!(
            c.index,
            IndexConfig::InvertedFile(InvertedFileConfig {
                lists: 0,
                probes: 4
            })
        );
        assert!(
            serde_yaml_ng::from_str::<ScoreFnConfig>("index: !inverted_file {list: 4}\n").is_err()
        );
        let c: ScoreFnConfig = serde_json::from_str(r#"{"index": "exact"}"#).unwrap();
        assert_eq!(c.index, IndexConfig::Exact);
        assert!(serde_yaml_ng::from_str::<ScoreFnConfig>("params: {knn: 3}\n").is_err());
        assert!(serde_yaml_ng::from_str::<ScoreFnConfig>("name: cosine\n").is_err());
    }

    #[test]
    fn validation_names_the_key() {
        let mut c = ScoreFnConfig::default();
        c.params.knn_number = 0;
        let e = c.validate().within("planner.score_fn").unwrap_err();
        assert_eq!(e.key, "planner.score_fn.params.knn_number");
        let mut c = ScoreFnConfig {
            index: IndexConfig::Approximate(ApproximateConfig {
                connectivity: 1,
                ..ApproximateConfig::default()
            }),
            ..ScoreFnConfig::default()
        };
        assert_eq!(
            c.validate().unwrap_err().key,
            "index.approximate.connectivity"
        );
        c.index = IndexConfig::Approximate(ApproximateConfig::default());
        assert!(c.validate().is_ok());
        c.mode = ScoreMode::Mean;
        assert_eq!(c.validate().unwrap_err().key, "index");
        c.mode = ScoreMode::Density;
        c.name = ScoreName::EuclideanDistance;
        assert_eq!(c.validate().unwrap_err().key, "index");
        c.name = ScoreName::CosineDistance;
        c.index = IndexConfig::InvertedFile(InvertedFileConfig {
            probes: 0,
            ..InvertedFileConfig::default()
        });
        assert_eq!(c.validate().unwrap_err().key, "index.inverted_file.probes");
        c.index = IndexConfig::InvertedFile(InvertedFileConfig::default());
        assert!(c.validate().is_ok());
        c.mode = ScoreMode::Maximum;
        let e = c.validate().unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.value.as_str()),
            ("index", "\"inverted_file\"")
        );
    }

    #[test]
    fn inverted_file_lists_default_to_the_square_root_of_the_bank() {
        let auto = InvertedFileConfig::default();
        assert_eq!(auto.lists_for(625_000), 791);
        assert_eq!(auto.lists_for(1), 1);
        let fixed = InvertedFileConfig {
            lists: 64,
            probes: 1,
        };
        assert_eq!((fixed.lists_for(1000), fixed.lists_for(10)), (64, 10));
    }
}
