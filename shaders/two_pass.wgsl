// Two-pass accumulation (thesis alg. 3-4): the sweep stores sweep data per sample, `gather`
// adds every direction's nearest sample at each cell into the persistent accumulator state
// (cells `accumulator_gathers` declines keep the state `accumulator_begin` gave them),
// and `finish` turns the state into output after the last batch. `gather` and `finish` run
// over the cells [cell_offset, cell_offset + cell_count); `acc_state` and `output` are bound
// as windows starting at cell_offset, so grids larger than one binding are done in chunks.

@group(0) @binding(4) var<storage, read_write> sweep_data: array<SweepData>;
@group(0) @binding(5) var<storage, read_write> acc_state: array<AccumulatorState>;
@group(0) @binding(6) var<storage, read_write> output: array<Output>;

fn store_sweep_data(sample: Sample, data: SweepData) {
    sweep_data[parts[sample.part].storage_base - parts[sample.part].storage_start + sample.storage] = data;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let local = gid.x + gid.y * groups.x * WORKGROUP_SIZE;
    if (local >= params.cell_count) {
        return;
    }
    let cell = params.cell_offset + local;
    var coords = cell_coords(cell);
    if (!accumulator_gathers(cell)) {
        if (params.first_batch != 0u) {
            acc_state[local] = accumulator_begin(cell, cell_centre(&coords));
        }
        return;
    }
    var acc: AccumulatorState;
    if (params.first_batch != 0u) {
        acc = accumulator_begin(cell, cell_centre(&coords));
    } else {
        acc = acc_state[local];
    }
    for (var p = 0u; p < params.part_count; p++) {
        let index = storage_index_cell(p, &coords);
        if (index != NO_SAMPLE) {
            accumulator_add(&acc, sweep_data[parts[p].storage_base - parts[p].storage_start + index], parts[p].direction);
        }
    }
    acc_state[local] = acc;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let local = gid.x + gid.y * groups.x * WORKGROUP_SIZE;
    if (local >= params.cell_count) {
        return;
    }
    output[local] = accumulator_finish(acc_state[local], params.cell_offset + local);
}
