//! File formats and file I/O that several layers share: atomic writes ([`fsio`]), PNG
//! images ([`image`]), line charts ([`chart`]) and TUM RGB-D sequences ([`tum`]). A leaf module: it imports
//! nothing of the crate but [`crate::error`].

pub mod chart;
pub mod fsio;
pub mod image;
pub mod tum;
