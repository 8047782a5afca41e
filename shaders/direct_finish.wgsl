// Finish pass of a direct-mode kernel: after the last batch, `direct_finish` turns each cell's
// atomics (`output`) into the final output (`result`).

@group(0) @binding(5) var<storage, read_write> result: array<FinishOutput>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let cell = gid.x + gid.y * groups.x * WORKGROUP_SIZE;
    if (cell >= params.cell_count) {
        return;
    }
    result[cell] = direct_finish(cell);
}
