//! The control thread's allocations inside the tick, counted in the real
//! binary (the tests prove none with `assert_no_alloc`, which aborts; this
//! measures what a long run on the robot did). `bk-runtime` installs
//! [`WatchingAlloc`]; [`crate::run::run_loop`] marks each tick's work with a
//! [`TickScope`]; the stop line reports [`tick_allocations`].

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

thread_local! {
    static IN_TICK: Cell<bool> = const { Cell::new(false) };
}

static TICK_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

/// The system allocator, counting the allocations a thread makes while it is
/// inside a [`TickScope`].
pub struct WatchingAlloc;

fn note() {
    if IN_TICK.try_with(Cell::get).unwrap_or(false) {
        TICK_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator.
unsafe impl GlobalAlloc for WatchingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's pointer, layout and size.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// The current thread is inside a tick until this is dropped.
pub struct TickScope(());

impl TickScope {
    /// Marks the start of a tick's work on this thread.
    pub fn enter() -> TickScope {
        IN_TICK.set(true);
        TickScope(())
    }
}

impl Drop for TickScope {
    fn drop(&mut self) {
        IN_TICK.set(false);
    }
}

/// Allocations made inside ticks so far (0 unless [`WatchingAlloc`] is installed).
pub fn tick_allocations() -> u64 {
    TICK_ALLOCATIONS.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_allocations_inside_a_tick_scope_count() {
        let a = WatchingAlloc;
        let layout = Layout::from_size_align(64, 8).unwrap();
        let before = tick_allocations();
        // SAFETY: a plain allocation freed with the same layout.
        unsafe {
            let p = a.alloc(layout);
            a.dealloc(p, layout);
        }
        assert_eq!(tick_allocations(), before, "outside a tick");
        {
            let _t = TickScope::enter();
            // SAFETY: as above.
            unsafe {
                let p = a.alloc(layout);
                let p = a.realloc(p, layout, 128);
                a.dealloc(p, Layout::from_size_align(128, 8).unwrap());
            }
        }
        assert_eq!(tick_allocations(), before + 2, "alloc and realloc inside");
        std::thread::spawn(move || {
            // SAFETY: as above.
            unsafe {
                let p = a.alloc(layout);
                a.dealloc(p, layout);
            }
        })
        .join()
        .unwrap();
        assert_eq!(
            tick_allocations(),
            before + 2,
            "another thread outside a tick"
        );
    }
}
