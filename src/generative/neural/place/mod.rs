//! `F_sim`, the place-recognition embedding of paper 000 (§III-B-1, §III-D): a ResNet-18-style
//! network mapping an RGB-D view to an embedding `h` whose cosine similarity says whether two
//! views show the same place, trained with the cosine embedding loss on view pairs labelled
//! `+1` when the headings differ by less than 45° and the positions by less than 1.5 m, `−1`
//! otherwise. The topological map ([`TopologicalMap`](crate::generative::location::TopologicalMap))
//! takes its `h_i` from it.
//!
//! * [`encoder`]: the network ([`PlaceEncoderConfig`], [`PlaceEncoder`]), embedding of views;
//! * [`loss`]: the cosine embedding loss;
//! * [`train`]: training on labelled pairs ([`PlacePair`]), seeded mini-batches;
//! * [`metrics`]: same-place vs different-place similarity, ROC AUC, precision at `s_th`;
//! * [`bundle`](self::PlaceEncoder::save_bundle): weights + configuration in one file;
//! * [`shipped`]: the `F_sim` trained on the procedural apartments.
//!
//! ```
//! use actinf::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig};
//! use actinf::generative::neural::ssm::SsmImage;
//! let cfg = PlaceEncoderConfig::tiny();
//! let enc = PlaceEncoder::new(cfg.clone(), 1)?;
//! let view = SsmImage::new(cfg.channels, cfg.height, cfg.width, vec![0.5; cfg.pixels()])?;
//! let h = enc.embed(&[view.clone(), view])?;
//! assert_eq!(h[0].len(), cfg.embedding_dim);
//! assert_eq!(h[0], h[1]);
//! # Ok::<(), actinf::Error>(())
//! ```

mod bundle;
pub mod encoder;
pub mod loss;
pub mod metrics;
pub mod shipped;
pub mod train;

pub use encoder::{PlaceEncoder, PlaceEncoderConfig};
pub use loss::cosine_embedding_loss;
pub use metrics::{SimilarityReport, cosine, roc_auc};
pub use train::{PlacePair, PlaceTrainConfig, train_place_encoder};
