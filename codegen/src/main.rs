//! The `polesynth` command line (the commands are in `polesynth::cli`).

use std::alloc::Layout;
use std::ffi::c_void;

/// The process's allocator, for Rust's allocations and GMP's alike (see
/// [`route_gmp_allocations`]). The engine gives every polynomial term its
/// own GMP integer and frees most of them microseconds later; with glibc's
/// allocator, allocating and freeing was about a third of `derive --json`
/// on large gains, and mimalloc makes the whole process 1.3–1.5× faster
/// (docs/performance.md, "The allocator"). The library does not choose an
/// allocator for the programs that link it; only this binary does.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    route_gmp_allocations();
    polesynth::cli::main()
}

/// Makes GMP allocate with mimalloc too: GMP calls `malloc` itself, past
/// Rust's global allocator, and its integers are most of the allocations.
/// mimalloc's own functions, which need no block sizes, so nothing depends
/// on the sizes GMP passes to `reallocate` and `free` (its manual does not
/// promise them exact for blocks it hands to callers, such as strings).
fn route_gmp_allocations() {
    extern "C" fn allocate(size: usize) -> *mut c_void {
        // SAFETY: mi_malloc takes any size; a null result is handled below.
        let p = unsafe { libmimalloc_sys::mi_malloc(size) };
        if p.is_null() {
            out_of_memory(size)
        }
        p
    }
    unsafe extern "C" fn reallocate(p: *mut c_void, _old: usize, size: usize) -> *mut c_void {
        // SAFETY: GMP passes a block it obtained from `allocate` or
        // `reallocate`, that is from mimalloc.
        let q = unsafe { libmimalloc_sys::mi_realloc(p, size) };
        if q.is_null() {
            out_of_memory(size)
        }
        q
    }
    unsafe extern "C" fn free(p: *mut c_void, _size: usize) {
        // SAFETY: as for `reallocate`.
        unsafe { libmimalloc_sys::mi_free(p) }
    }
    // GMP has no way to report a failed allocation (its default prints a
    // message and aborts); neither has this.
    fn out_of_memory(size: usize) -> ! {
        std::alloc::handle_alloc_error(
            Layout::from_size_align(size.max(1), 16).unwrap_or(Layout::new::<u128>()),
        )
    }
    // SAFETY: GMP requires that no GMP object allocated with the previous
    // functions be alive; this runs first in `main`, before any exists.
    unsafe {
        gmp_mpfr_sys::gmp::set_memory_functions(Some(allocate), Some(reallocate), Some(free));
    }
}
