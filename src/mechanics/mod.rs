//! Mechanics: constant-strain triangles with thermal stress (`cst`), the Munjiza/Yan joint law
//! (`joint`), the step's force passes (`forces`), the central-difference update and the stable
//! step (`integrate`), loads and supports (`conditions`), materials, the subdomain's problem
//! (`problem`) and its Newton equilibrium (`newton`). Kernels are plain functions over slices;
//! only `problem` and `newton` reach other ranks, through `comm`.

pub mod conditions;
pub mod cst;
pub mod forces;
pub mod integrate;
pub mod joint;
pub mod material;
pub mod newton;
pub mod problem;
pub mod ties;
