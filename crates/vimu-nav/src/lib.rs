//! Navigation evaluation: the GNSS/INS filters and smoothers that the virtual IMU feeds.

pub mod graph;

pub use graph::{
    FactorGraphBackend, GraphEpoch, GraphError, GraphProblem, GraphSolution, ImuNoise, PyGtsam, SolveMode,
};
