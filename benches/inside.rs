//! Inside-outside voxelisation bench (filled in below).
fn main() {}
