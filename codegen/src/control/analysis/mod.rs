//! Analyses of a set of designed laws, each returning what it found: [`finite`] (every constant
//! finite; the kernels it traced on the way) and [`margins`] (robustness of the sampled loop).
//! Both read the law-independent design and the laws' designs, never the [`super::design::Design`]
//! they end up in.

pub mod finite;
pub mod margins;
