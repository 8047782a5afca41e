//! Adapter selection and the device the runtime uses.

use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use linesweep_core::PlanLimits;
use linesweep_wgsl::Kernel;
use serde::Serialize;

use crate::error::RuntimeError;
use crate::prepared::SweepPipelines;

/// How long any single wait on a GPU may take before the run fails.
pub const GPU_TIMEOUT: Duration = Duration::from_secs(120);

/// How long any single wait on a CPU device (lavapipe) may take before the run fails. Such a
/// device compiles a kernel when it first runs it, inside the wait: llvmpipe took over 120 s
/// for the AO kernel with 512-entry stacks in the thread's own memory (`--falloff inf` at
/// 512x512), and its sweeps run a hundred times longer than a GPU's.
pub const CPU_DEVICE_TIMEOUT: Duration = Duration::from_secs(1200);

/// What the runtime knows about its adapter, as `lscli info` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterSummary {
    /// Adapter name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Backend, e.g. "Vulkan".
    pub backend: String,
    /// Device type, e.g. "Cpu" or "DiscreteGpu".
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version string.
    pub driver_info: String,
    /// Largest storage buffer binding in bytes.
    pub max_storage_buffer_binding_size: u64,
    /// Largest buffer in bytes.
    pub max_buffer_size: u64,
    /// Most workgroups per dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
    /// Most invocations per workgroup.
    pub max_compute_invocations_per_workgroup: u32,
    /// Most workgroup memory one workgroup may use, in bytes.
    pub max_compute_workgroup_storage_size: u32,
    /// Most storage buffers per shader stage.
    pub max_storage_buffers_per_shader_stage: u32,
    /// Whether `SHADER_FLOAT32_ATOMIC` (float `atomicAdd` on storage buffers) is enabled.
    pub float32_atomics: bool,
    /// Whether GPU timestamp queries are enabled.
    pub timestamps: bool,
    /// Loop iterations one shader invocation may run, all its loops together, before the
    /// driver ends every loop of it early without an error; `None` where no such limit is
    /// known. [`LLVMPIPE_LOOP_ITERATIONS`] on llvmpipe (lavapipe).
    pub loop_iteration_limit: Option<u64>,
}

impl AdapterSummary {
    /// Whether the adapter is a CPU device (lavapipe), not a GPU.
    pub fn is_cpu(&self) -> bool {
        self.device_type == "Cpu"
    }
}

/// The loop iterations llvmpipe lets one shader invocation run: Mesa's
/// `LP_MAX_TGSI_LOOP_ITERATIONS`, a counter that every loop of the invocation decrements and
/// that, once spent, breaks out of every loop (silently: a ray walked by one thread simply
/// stops). A lavapipe kernel whose threads may loop more must split their work.
pub const LLVMPIPE_LOOP_ITERATIONS: u64 = 65_535;

/// Kernels whose compiled pipelines a context keeps for later runs.
const CACHED_KERNELS: usize = 16;

/// A wgpu device and queue chosen for line sweeping.
#[derive(Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description and the limits in use.
    pub summary: AdapterSummary,
    /// Pipelines of the kernels run lately, most recent last.
    pipelines: Mutex<Vec<Arc<SweepPipelines>>>,
    /// Told after each batch of a run.
    observer: Mutex<BatchHook>,
}

/// A function told `(batches done, batches in all)` after each batch a run on the context
/// finishes (and after each dispatch of a pointwise reference), e.g. to drive a progress bar.
pub type BatchObserver = Arc<dyn Fn(usize, usize) + Send + Sync>;

/// The observer slot of a context.
#[derive(Default)]
struct BatchHook(Option<BatchObserver>);

impl std::fmt::Debug for BatchHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "BatchHook(set)" } else { "BatchHook(none)" })
    }
}

impl GpuContext {
    /// Opens the adapter chosen by `LINESWEEP_ADAPTER` (substring of the name, any case), else
    /// `WGPU_ADAPTER_NAME`, else the best adapter (primary backends unless `WGPU_BACKEND` names
    /// others), with the adapter's own limits and float atomics and timestamps where
    /// available. Every context comes from the process's one wgpu instance, and threads open
    /// theirs one at a time.
    pub fn new() -> Result<Self, RuntimeError> {
        let _opening = opening_lock();
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, RuntimeError> {
        let instance = instance();
        let wanted = std::env::var("LINESWEEP_ADAPTER")
            .ok()
            .or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok())
            .filter(|s| !s.is_empty());
        let adapter = match &wanted {
            Some(name) => adapter_named(&instance, name).await?,
            None => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    force_fallback_adapter: false,
                    compatible_surface: None,
                    ..Default::default()
                })
                .await
                .map_err(|e| RuntimeError::NoAdapter(format!(" ({e})")))?,
        };
        Self::open(&adapter).await
    }

    /// Opens the devices of a multi-device run, each with its own queue. `spec` is
    /// - `all`: one device on every GPU adapter (or on the CPU adapter where there is no GPU);
    /// - a count `N`: N devices on the GPU adapters in turn, so with fewer adapters than N
    ///   some adapters get several devices (on lavapipe, N devices of one adapter: the same
    ///   code path as N GPUs);
    /// - comma-separated substrings of adapter names, one device each (`nvidia,nvidia`).
    pub fn open_many(spec: &str) -> Result<Vec<Self>, RuntimeError> {
        let _opening = opening_lock();
        pollster::block_on(Self::open_many_async(spec))
    }

    async fn open_many_async(spec: &str) -> Result<Vec<Self>, RuntimeError> {
        let spec = spec.trim();
        let instance = instance();
        if spec.is_empty() {
            return Err(RuntimeError::Input("the adapter list is empty (use all, a count or names)".into()));
        }
        let adapters: Vec<wgpu::Adapter> = if spec == "all" || spec.parse::<usize>().is_ok() {
            let all = instance.enumerate_adapters(wgpu::Backends::PRIMARY).await;
            let gpus: Vec<wgpu::Adapter> =
                all.iter().filter(|a| a.get_info().device_type != wgpu::DeviceType::Cpu).cloned().collect();
            let pool = if gpus.is_empty() { all } else { gpus };
            if pool.is_empty() {
                return Err(RuntimeError::NoAdapter(String::new()));
            }
            let count = match spec.parse::<usize>() {
                Ok(0) => return Err(RuntimeError::Input("at least one device is needed".into())),
                Ok(n) => n,
                Err(_) => pool.len(),
            };
            (0..count).map(|i| pool[i % pool.len()].clone()).collect()
        } else {
            let mut picked = Vec::new();
            for name in spec.split(',').map(str::trim) {
                picked.push(adapter_named(&instance, name).await?);
            }
            picked
        };
        let mut contexts = Vec::with_capacity(adapters.len());
        for adapter in &adapters {
            contexts.push(Self::open(adapter).await?);
        }
        Ok(contexts)
    }

    /// Opens a device on `adapter` with its own limits, and float atomics and timestamps
    /// where it has them.
    async fn open(adapter: &wgpu::Adapter) -> Result<Self, RuntimeError> {
        let info = adapter.get_info();
        let features =
            adapter.features() & (wgpu::Features::SHADER_FLOAT32_ATOMIC | wgpu::Features::TIMESTAMP_QUERY);
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("linesweep"),
                required_features: features,
                required_limits: limits.clone(),
                ..Default::default()
            })
            .await
            .map_err(|e| RuntimeError::RequestDevice {
                adapter: info.name.clone(),
                message: e.to_string(),
            })?;
        Ok(Self::from_device(device, queue, &info))
    }

    /// Wraps a device and queue the application already owns (bring your own device): the
    /// runtime uses the limits and features the device was created with, as `device.limits()`
    /// and `device.features()` report them, and never creates a device of its own. `info` is
    /// the adapter's description (`adapter.get_info()`), used for reports and for
    /// adapter-specific limits (e.g. lavapipe's). Float atomics and timestamps are used when
    /// the device has `SHADER_FLOAT32_ATOMIC` / `TIMESTAMP_QUERY`; neither is required.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, info: &wgpu::AdapterInfo) -> Self {
        let limits = device.limits();
        let features = device.features();
        let summary = AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
            max_compute_workgroup_storage_size: limits.max_compute_workgroup_storage_size,
            max_storage_buffers_per_shader_stage: limits.max_storage_buffers_per_shader_stage,
            float32_atomics: features.contains(wgpu::Features::SHADER_FLOAT32_ATOMIC),
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
            loop_iteration_limit: info.name.contains("llvmpipe").then_some(LLVMPIPE_LOOP_ITERATIONS),
        };
        Self {
            device,
            queue,
            summary,
            pipelines: Mutex::new(Vec::new()),
            observer: Mutex::new(BatchHook::default()),
        }
    }

    /// Sets (or with `None` clears) the function told about every finished batch.
    pub fn observe_batches(&self, observer: Option<BatchObserver>) {
        self.observer.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).0 = observer;
    }

    /// Tells the observer that `done` of `total` batches are finished.
    pub(crate) fn batch_done(&self, done: usize, total: usize) {
        let observer = self.observer.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).0.clone();
        if let Some(f) = observer {
            f(done, total);
        }
    }

    /// The compiled pipelines of `kernel`: from this context's cache of the last
    /// `CACHED_KERNELS` (16) kernel sources, else compiled now and cached, so that runs (e.g. the
    /// jobs of a batch) with the same kernel compile it once.
    pub fn pipelines_for(&self, kernel: &Kernel) -> Arc<SweepPipelines> {
        let mut cache = self.pipelines.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(i) = cache.iter().position(|p| p.serves(kernel)) {
            let hit = cache.remove(i);
            cache.push(Arc::clone(&hit));
            return hit;
        }
        let compiled = Arc::new(SweepPipelines::new(self, kernel));
        if cache.len() == CACHED_KERNELS {
            cache.remove(0);
        }
        cache.push(Arc::clone(&compiled));
        compiled
    }

    /// Plan limits of this device: one binding may hold at most
    /// `min(max_storage_buffer_binding_size, max_buffer_size)` bytes, rounded down to 256.
    pub fn plan_limits(&self) -> PlanLimits {
        let s = &self.summary;
        PlanLimits::binding(s.max_storage_buffer_binding_size.min(s.max_buffer_size) / 256 * 256)
    }

    /// The f32 atomic-add store suited to this device: native float atomics where
    /// `SHADER_FLOAT32_ATOMIC` is enabled, the compare-exchange loop otherwise.
    pub fn atomic_add_f32(&self) -> linesweep_wgsl::AtomicAddF32 {
        linesweep_wgsl::AtomicAddF32 { native: self.summary.float32_atomics }
    }

    /// The longest single wait on this device: [`CPU_DEVICE_TIMEOUT`] on CPU devices, else
    /// [`GPU_TIMEOUT`].
    pub fn timeout(&self) -> Duration {
        if self.summary.is_cpu() { CPU_DEVICE_TIMEOUT } else { GPU_TIMEOUT }
    }

    /// Blocks until all submitted work is done, at most [`Self::timeout`].
    pub fn wait(&self) -> Result<(), RuntimeError> {
        self.poll_until(None)
    }

    /// Blocks until the submission `submitted` (and every one before it) is done, at most
    /// [`Self::timeout`]: on a device that threads share, not for work submitted after it.
    pub fn wait_for(&self, submitted: wgpu::SubmissionIndex) -> Result<(), RuntimeError> {
        self.poll_until(Some(submitted))
    }

    fn poll_until(&self, submission_index: Option<wgpu::SubmissionIndex>) -> Result<(), RuntimeError> {
        let timeout = self.timeout();
        match self.device.poll(wgpu::PollType::Wait { submission_index, timeout: Some(timeout) }) {
            Ok(_) => Ok(()),
            Err(wgpu::PollError::Timeout) => Err(RuntimeError::Timeout(timeout.as_secs())),
            Err(e) => Err(RuntimeError::Gpu(e.to_string())),
        }
    }
}

/// The process's one instance, which adapters are found on: Vulkan, Metal and DX12 unless
/// `WGPU_BACKEND` asks for others (probing GL through EGL on a headless machine only prints
/// noise). One instance for every context, opened one at a time ([`opening_lock`]): NVIDIA's
/// Linux driver (580.178.04, H100) hung `tests/gpu_direct_float.rs` in 4 of 8 runs when the
/// test harness's threads each made an instance and a device at once.
fn instance() -> wgpu::Instance {
    static INSTANCE: OnceLock<wgpu::Instance> = OnceLock::new();
    INSTANCE
        .get_or_init(|| {
            let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
            descriptor.backends = wgpu::Backends::PRIMARY;
            wgpu::Instance::new(descriptor.with_env())
        })
        .clone()
}

/// Held while a context finds its adapter and opens its device, so that threads open them one
/// at a time ([`instance`]). A thread that panicked while holding it left nothing half made
/// that another must see, so a poisoned lock is taken as it is.
fn opening_lock() -> std::sync::MutexGuard<'static, ()> {
    static OPENING: Mutex<()> = Mutex::new(());
    OPENING.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The first adapter whose name contains `name` (any case).
async fn adapter_named(instance: &wgpu::Instance, name: &str) -> Result<wgpu::Adapter, RuntimeError> {
    let needle = name.to_lowercase();
    let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
    let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
    adapters
        .into_iter()
        .find(|a| a.get_info().name.to_lowercase().contains(&needle))
        .ok_or_else(|| RuntimeError::NoAdapter(format!(" matching \"{name}\" (have: {})", names.join(", "))))
}
