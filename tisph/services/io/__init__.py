"""Writers and readers: HDF5 snapshots + XDMF, summary.json, checkpoints. Every file is
written under a temporary name and renamed, so a killed run never leaves a half-written file."""
