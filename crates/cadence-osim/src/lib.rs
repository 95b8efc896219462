//! Reading OpenSim files into Cadence: models (`.osim`, OpenSim 2.x, 3.x and 4.x) and data
//! (`.sto`/`.mot` storage tables, `.trc` marker trajectories); a model evaluated at a pose
//! (`eval`, behind `cadence eval`).
//!
//! Every reader returns [`Error`] values that name the file, and where known the line and the
//! element; none panics on bad input.

pub mod error;
pub mod eval;
pub mod external_loads;
pub mod filter;
pub mod function_paths;
pub mod osim;
pub mod storage;
pub mod trc;

pub use error::{Error, Result};
pub use osim::{parse_osim, read_osim, OsimModel, ReadOptions, Report};
pub use external_loads::{read_external_loads, ExternalLoads};
pub use storage::{read_storage, write_storage, Table};
pub use trc::{read_trc, MarkerTable};
