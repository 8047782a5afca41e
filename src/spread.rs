//! One sweep plan over several devices (thesis 8.1: directions are independent and the
//! accumulation is a sum): the plan's batches are shared out by samples, every device sweeps
//! and gathers its own batches into its own accumulator, and the accumulated words are summed
//! on the host ([`Kernel::combine`]) and finished on the first device.

use std::time::Instant;

use linesweep_wgsl::{Kernel, WordSum};

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::executor::{BatchReport, RunOutput, SweepJob, Timing, core_for, finalize, run, validate_job};
use crate::gpu::{read_back, scoped, timestamps_trusted};

/// Samples each batch sweeps (the work it gives a device).
fn batch_samples(job: &SweepJob<'_>) -> Vec<u64> {
    job.plan
        .batches
        .iter()
        .map(|b| {
            b.parts
                .iter()
                .map(|p| {
                    job.patterns[p.direction].rays()[p.rays.clone()]
                        .iter()
                        .map(|r| r.steps as u64)
                        .sum::<u64>()
                })
                .sum()
        })
        .collect()
}

/// The batches of each of `devices` devices, in plan order: largest batch first to the least
/// loaded device. Deterministic.
pub fn share_batches(samples: &[u64], devices: usize) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..samples.len()).collect();
    order.sort_by_key(|&i| (std::cmp::Reverse(samples[i]), i));
    let mut load = vec![0u64; devices.max(1)];
    let mut shares = vec![Vec::new(); devices.max(1)];
    for i in order {
        let d = (0..load.len()).min_by_key(|&d| (load[d], d)).expect("at least one device");
        load[d] += samples[i];
        shares[d].push(i);
    }
    for share in &mut shares {
        share.sort_unstable();
    }
    shares
}

/// Sums `other` into `sum` word by word.
fn add_words(sum: &mut [u8], other: &[u8], words: WordSum) {
    for (a, b) in sum.chunks_exact_mut(4).zip(other.chunks_exact(4)) {
        let (x, y) = (u32::from_le_bytes(a.try_into().unwrap()), u32::from_le_bytes(b.try_into().unwrap()));
        let z = match words {
            WordSum::U32 => x.wrapping_add(y),
            WordSum::F32 => (f32::from_bits(x) + f32::from_bits(y)).to_bits(),
        };
        a.copy_from_slice(&z.to_le_bytes());
    }
}

/// Runs `job` with `kernel` spread over `contexts` (see the module documentation); blocks
/// until the output is read back. Integer sums equal the one-device run exactly; float sums
/// differ by rounding only. One context, or a plan of one batch, is a plain
/// [`run`]. Fails for kernels whose accumulation does not combine ([`Kernel::combine`]).
pub fn run_spread(
    contexts: &[GpuContext],
    kernel: &Kernel,
    job: &SweepJob<'_>,
) -> Result<RunOutput, RuntimeError> {
    let start = Instant::now();
    let samples = batch_samples(job);
    let used = contexts.len().min(samples.len());
    if used == 0 {
        return Err(RuntimeError::Input("no device to run on".into()));
    }
    if used == 1 {
        return run(&contexts[0], kernel, job);
    }
    let Some(words) = kernel.combine else {
        return Err(RuntimeError::Input(
            "this kernel's accumulation does not say how partial results combine, so it runs on one device"
                .into(),
        ));
    };
    for ctx in &contexts[..used] {
        validate_job(ctx, kernel, job)?;
    }
    scoped_all(
        &contexts[..used],
        Box::new(|| spread(&contexts[..used], kernel, job, words, (&samples, start))),
    )
}

/// Runs `f` with every device's validation and out-of-memory errors captured.
fn scoped_all<'a, T>(
    contexts: &[GpuContext],
    f: Box<dyn FnOnce() -> Result<T, RuntimeError> + 'a>,
) -> Result<T, RuntimeError> {
    match contexts.split_first() {
        None => f(),
        Some((ctx, rest)) => scoped(ctx, || scoped_all(rest, f)),
    }
}

fn spread(
    contexts: &[GpuContext],
    kernel: &Kernel,
    job: &SweepJob<'_>,
    words: WordSum,
    (samples, start): (&[u64], Instant),
) -> Result<RunOutput, RuntimeError> {
    let used = contexts.len();
    let shares = share_batches(samples, used);
    let shape = job.shape();
    let total = job.patterns.len() as u32;
    let mut cores = Vec::with_capacity(used);
    let mut pending = Vec::new();
    let mut last_of_first = None;
    for (device, (ctx, share)) in contexts.iter().zip(&shares).enumerate() {
        let core = core_for(ctx, kernel, job)?;
        for (k, &index) in share.iter().enumerate() {
            let resources = core.batch(ctx, kernel, &shape, (index, k == 0), total)?;
            let gathers = core.passes(false).gathers;
            let (mut encoder, timer) = core.encode_batch(ctx, &resources, false);
            if let Some(t) = &timer {
                t.resolve(&mut encoder);
            }
            let submitted = ctx.queue.submit([encoder.finish()]);
            pending.push((device, index, resources.threads, gathers, timer, submitted));
            if device == 0 && k + 1 == share.len() {
                last_of_first = Some(resources);
            }
        }
        cores.push(core);
    }
    let mut batches = Vec::with_capacity(pending.len());
    for (device, index, threads, gathers, timer, submitted) in pending {
        let times = match &timer {
            Some(t) => t.read(&contexts[device], submitted)?,
            None => Vec::new(),
        };
        let batch = &job.plan.batches[index];
        batches.push(BatchReport::measured(batch, threads, gathers, (&times, timer.is_some()), device));
    }
    let mut sum = Vec::new();
    for (ctx, core) in contexts.iter().zip(&cores) {
        core.check_loop_cut(ctx)?;
        let part = read_back(ctx, core.accumulated(), core.accumulated().size())?;
        if sum.is_empty() {
            sum = part;
        } else {
            add_words(&mut sum, &part, words);
        }
    }
    let (ctx, core) = (&contexts[0], &cores[0]);
    ctx.queue.write_buffer(core.accumulated(), 0, &sum);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    core.record_finish(&mut encoder, last_of_first.as_ref().expect("the first device has a batch"));
    ctx.queue.submit([encoder.finish()]);
    batches.sort_by_key(|b| b.device);
    let timing = if contexts.iter().all(timestamps_trusted) { Timing::Timestamps } else { Timing::Wall };
    let mut out = finalize(
        ctx,
        kernel,
        &shape,
        &core.buffers.output,
        (batches, core.chunks.len()),
        (None, timing),
        start,
    )?;
    let mut names: Vec<&str> = contexts.iter().map(|c| c.summary.name.as_str()).collect();
    names.dedup();
    out.report.adapter = names.join(" + ");
    out.report.devices = used;
    Ok(out)
}
