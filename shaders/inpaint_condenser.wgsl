// A piece of the inpainting sweep kernel (src/apps/inpaint/sweep.rs assembles it): the condenser's
// helpers.
fn is_known(cell: u32) -> bool {
    return ((known_bits[cell >> 5u] >> (cell & 31u)) & 1u) != 0u;
}
