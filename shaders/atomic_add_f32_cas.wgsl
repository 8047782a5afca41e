// A piece of the direct-mode kernels (crates/linesweep-wgsl/src/stores.rs adds it where the
// device has no f32 atomics): adds `value` to the f32 whose bits are `output[index]`, by a
// compare-exchange loop.
fn atomic_add_f32_cas(index: u32, value: f32) {
    var old = atomicLoad(&output[index]);
    loop {
        let swapped = atomicCompareExchangeWeak(&output[index], old, bitcast<u32>(bitcast<f32>(old) + value));
        if (swapped.exchanged) { break; }
        old = swapped.old_value;
    }
}
