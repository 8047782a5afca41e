//! What the jobs of one `lscli` run share: the GPU context, opened on first use, and the
//! decoded inputs that more than one job of a batch reads.

use std::any::Any;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use linesweep::{BatchObserver, GpuContext};

use crate::Failure;

/// One decoded input: what was decoded (`kind`, e.g. `"depth"`), from which file (or built-in
/// name) and with which decoding options (`variant`, e.g. the PNG depth scale); or work derived
/// from one input alone (e.g. a mesh's BVH), which the cache keeps and drops the same way.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct InputKey {
    kind: &'static str,
    path: PathBuf,
    variant: String,
    derived: bool,
    /// A second file the derived work comes from (an inpainting mask), dropped with it too.
    also: Option<PathBuf>,
}

impl InputKey {
    /// The key of `path` decoded as `kind` with options `variant`. The path is made
    /// canonical where the file exists, so two spellings of one file share an entry.
    pub(crate) fn new(kind: &'static str, path: &Path, variant: impl Into<String>) -> Self {
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        Self { kind, path, variant: variant.into(), derived: false, also: None }
    }

    /// The key of work derived from the input `path` alone (`kind`, e.g. `"bvh"`): dropped
    /// with the input's other entries when a job rewrites `path`.
    pub(crate) fn derived(kind: &'static str, path: &Path) -> Self {
        Self { derived: true, ..Self::new(kind, path, "") }
    }

    /// The key of work derived from the input `path` decoded with options `variant` (`kind`,
    /// e.g. `"gpu depth"`): dropped with its input like [`InputKey::derived`].
    pub(crate) fn derived_from(kind: &'static str, path: &Path, variant: impl Into<String>) -> Self {
        Self { derived: true, ..Self::new(kind, path, variant) }
    }

    /// The key of work derived from two input files (an image and its mask): dropped when
    /// either is written over.
    pub(crate) fn derived_from_both(kind: &'static str, path: &Path, also: &Path) -> Self {
        let also = std::fs::canonicalize(also).unwrap_or_else(|_| also.to_path_buf());
        Self { also: Some(also), ..Self::derived(kind, path) }
    }

    /// Whether this is derived work rather than a decoded input.
    pub(crate) fn is_derived(&self) -> bool {
        self.derived
    }

    /// The file (or built-in name) this input was decoded from.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }
}

/// Decoded inputs kept between jobs. Only inputs that a later job of the batch still reads
/// are kept ([`InputCache::expect`] counts the reads up front), and each is dropped after its
/// last reader, so a long batch holds no more than its jobs share.
#[derive(Default)]
pub(crate) struct InputCache {
    reads_left: HashMap<InputKey, usize>,
    items: HashMap<InputKey, Arc<dyn Any + Send + Sync>>,
    served: Vec<InputKey>,
}

impl InputCache {
    /// Announces that one job will read each of `keys`.
    pub(crate) fn expect(&mut self, keys: &[InputKey]) {
        for key in keys {
            *self.reads_left.entry(key.clone()).or_default() += 1;
        }
    }

    /// The input `key`, from the cache or decoded by `load` (and kept if another job reads it).
    pub(crate) fn get<T: Any + Send + Sync>(
        &mut self,
        key: InputKey,
        load: impl FnOnce() -> Result<T, Failure>,
    ) -> Result<Arc<T>, Failure> {
        if let Some(item) = self.cached(&key) {
            return Ok(item);
        }
        let item = Arc::new(load()?);
        if self.reads_left.get(&key).is_some_and(|&n| n > 1) {
            self.items.insert(key, item.clone());
        }
        Ok(item)
    }

    /// The input `key` if the cache holds it (counted as served), else `None`.
    pub(crate) fn cached<T: Any + Send + Sync>(&mut self, key: &InputKey) -> Option<Arc<T>> {
        let item = self.items.get(key).cloned()?.downcast::<T>().ok()?;
        self.served.push(key.clone());
        Some(item)
    }

    /// Marks one job's reads of `keys` as done, dropping inputs no later job reads.
    pub(crate) fn done(&mut self, keys: &[InputKey]) {
        for key in keys {
            if let Some(n) = self.reads_left.get_mut(key) {
                *n = n.saturating_sub(1);
                if *n == 0 {
                    self.reads_left.remove(key);
                    self.items.remove(key);
                }
            }
        }
    }

    /// Drops every input decoded from `path` (a job has just written that file).
    pub(crate) fn invalidate(&mut self, path: &Path) {
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        self.items.retain(|key, _| key.path != path && key.also.as_ref() != Some(&path));
    }

    /// The inputs served from the cache since the last call, in order.
    pub(crate) fn take_served(&mut self) -> Vec<InputKey> {
        std::mem::take(&mut self.served)
    }
}

/// The GPU context (opened on the first job that needs it, once) and the input cache.
#[derive(Default)]
pub(crate) struct Session {
    gpu: Option<Result<GpuContext, Failure>>,
    /// The devices of `--adapters`, opened once per spec.
    spread: Option<(String, Result<Vec<GpuContext>, Failure>)>,
    /// Told about every finished batch on the session's devices.
    observer: Option<BatchObserver>,
    /// Decoded inputs shared between jobs.
    pub(crate) inputs: InputCache,
}

impl Session {
    /// The GPU context, opened on first use. A failure to open it is remembered, so a batch
    /// does not retry the adapter for every job.
    pub(crate) fn gpu(&mut self) -> Result<&GpuContext, Failure> {
        let observer = self.observer.clone();
        self.gpu
            .get_or_insert_with(|| {
                let ctx = GpuContext::new().map_err(Failure::from)?;
                ctx.observe_batches(observer);
                Ok(ctx)
            })
            .as_ref()
            .map_err(Failure::clone)
    }

    /// Work on the GPU kept in the input cache under `key` for later jobs (made by `make` on the
    /// GPU context, opened on first use, when the cache does not hold it), with the job
    /// report's `reused` entry `WHAT:PATH` when it came from the cache.
    pub(crate) fn kept_on_gpu<T: Any + Send + Sync>(
        &mut self,
        key: InputKey,
        what: &str,
        make: impl FnOnce(&GpuContext) -> Result<T, Failure>,
    ) -> Result<(Arc<T>, Option<String>), Failure> {
        if let Some(kept) = self.inputs.cached::<T>(&key) {
            return Ok((kept, Some(format!("{what}:{}", key.path().display()))));
        }
        self.gpu()?;
        let Some(Ok(ctx)) = &self.gpu else { unreachable!("opened above") };
        Ok((self.inputs.get(key, || make(ctx))?, None))
    }

    /// Has `observer` told about every batch the session's devices finish (a progress bar
    /// over a long job's batches).
    pub(crate) fn observe_batches(&mut self, observer: BatchObserver) {
        self.observer = Some(observer);
    }

    /// The devices `spec` names (see [`GpuContext::open_many`]), opened on first use of that
    /// spec and kept while jobs ask for the same one.
    pub(crate) fn devices(&mut self, spec: &str) -> Result<&[GpuContext], Failure> {
        if self.spread.as_ref().is_none_or(|(s, _)| s != spec) {
            let devices = GpuContext::open_many(spec).map_err(Failure::from);
            for ctx in devices.iter().flatten() {
                ctx.observe_batches(self.observer.clone());
            }
            self.spread = Some((spec.to_string(), devices));
        }
        match &self.spread {
            Some((_, Ok(devices))) => Ok(devices),
            Some((_, Err(e))) => Err(e.clone()),
            None => unreachable!("set above"),
        }
    }

    /// The adapter's name and backend once a job has opened it.
    pub(crate) fn device(&self) -> Option<String> {
        match &self.gpu {
            Some(Ok(ctx)) => Some(format!("{} ({})", ctx.summary.name, ctx.summary.backend)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::{InputCache, InputKey};

    /// Work derived from an input (a mesh's BVH) is a cache entry of its own: kept while a
    /// later job reads it, served without reloading, and dropped with the input's other
    /// entries when a job writes over the input's file.
    #[test]
    fn derived_work_is_kept_for_later_readers_and_dropped_with_its_input() {
        let path = Path::new("no/such/dir/part.obj");
        let (mesh, bvh) = (InputKey::new("mesh", path, ""), InputKey::derived("bvh", path));
        assert_ne!(mesh, bvh);
        assert!(bvh.is_derived() && !mesh.is_derived());
        let mut cache = InputCache::default();
        for _ in 0..3 {
            cache.expect(&[mesh.clone(), bvh.clone()]);
        }
        assert!(cache.cached::<u32>(&bvh).is_none());
        assert_eq!(*cache.get(bvh.clone(), || Ok(7u32)).unwrap(), 7);
        assert_eq!(*cache.get(mesh.clone(), || Ok(1u32)).unwrap(), 1);
        cache.done(&[mesh.clone(), bvh.clone()]);
        assert_eq!(cache.cached::<u32>(&bvh).as_deref(), Some(&7));
        assert_eq!(cache.take_served(), std::slice::from_ref(&bvh));
        cache.invalidate(path);
        assert!(cache.cached::<u32>(&bvh).is_none() && cache.cached::<u32>(&mesh).is_none());
        let rebuilt = cache.get(bvh.clone(), || Ok(8u32)).unwrap();
        assert_eq!(*rebuilt, 8, "a job after the rewrite builds it again");
        cache.done(&[mesh.clone(), bvh.clone()]);
        cache.done(&[mesh, bvh.clone()]);
        assert!(cache.cached::<u32>(&bvh).is_none(), "dropped after its last reader");
    }
}
