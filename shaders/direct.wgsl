// Direct accumulation (thesis alg. 2): each sample's sweep data goes straight into the
// output through the store's atomic operation.

fn store_sweep_data(sample: Sample, data: SweepData) {
    direct_store(sample, data);
}
