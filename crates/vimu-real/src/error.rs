/// What can stop a study.
#[derive(Debug, thiserror::Error)]
pub enum RealError {
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Io(#[from] vimu_io::Error),
    #[error(transparent)]
    Pair(#[from] vimu_pair::PairError),
    #[error(transparent)]
    Model(#[from] vimu_model::ModelError),
    #[error(transparent)]
    Report(#[from] vimu_report::ReportError),
}
