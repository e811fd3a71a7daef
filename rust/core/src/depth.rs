//! Top-down depth images (paper III.B). Being written: see issue "Rust core, part 1", item 6.
