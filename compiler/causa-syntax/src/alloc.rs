//! tree-sitter's C runtime allocates with mimalloc instead of libc `malloc`.
//!
//! A parse allocates (and a dropped tree frees) a few blocks per syntax
//! node; with glibc's `malloc` and `free` that was about a tenth of the
//! parse time (issue 2). mimalloc is already the `causa` binary's global
//! allocator; here its C functions serve tree-sitter directly (no size
//! header is needed, as it would be through Rust's `GlobalAlloc`, and its
//! blocks keep `malloc`'s 16-byte alignment).
//!
//! Invariant: [`install`] runs before tree-sitter allocates anything, since
//! a block from libc `malloc` must never reach `mi_free`. Every use of
//! tree-sitter in the workspace starts from [`crate::language`] or this
//! crate's parser, and both install first.

use libmimalloc_sys as mi;
use std::ffi::c_void;
use std::sync::Once;

/// Point tree-sitter's allocator at mimalloc, once.
pub(crate) fn install() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        // SAFETY: the four functions are one allocator family (mimalloc),
        // never return null for a non-zero size (they abort instead, as
        // tree-sitter's default allocator does), return blocks aligned as
        // `malloc`'s, and this runs once, before the first tree-sitter
        // object exists (module invariant); `Once` orders it before every
        // other thread's first use.
        unsafe {
            tree_sitter::set_allocator(Some(tree_sitter::Allocator {
                malloc: ts_malloc,
                calloc: ts_calloc,
                realloc: ts_realloc,
                free: mi::mi_free,
            }));
        }
    });
}

/// tree-sitter cannot handle a failed allocation; neither does its own
/// default allocator, which aborts the same way.
fn out_of_memory() -> ! {
    std::process::abort()
}

unsafe extern "C" fn ts_malloc(size: usize) -> *mut c_void {
    // SAFETY: plain allocation.
    let p = unsafe { mi::mi_malloc(size) };
    if p.is_null() && size != 0 {
        out_of_memory();
    }
    p
}

unsafe extern "C" fn ts_calloc(count: usize, size: usize) -> *mut c_void {
    let Some(bytes) = count.checked_mul(size) else {
        out_of_memory();
    };
    // SAFETY: plain zeroed allocation.
    let p = unsafe { mi::mi_zalloc(bytes) };
    if p.is_null() && bytes != 0 {
        out_of_memory();
    }
    p
}

unsafe extern "C" fn ts_realloc(ptr: *mut c_void, size: usize) -> *mut c_void {
    // SAFETY: tree-sitter passes back null or a block from these functions.
    let p = unsafe { mi::mi_realloc(ptr, size) };
    if p.is_null() && size != 0 {
        out_of_memory();
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_keep_alignment_and_contents() {
        install();
        // SAFETY: the functions are used as tree-sitter uses them.
        unsafe {
            let p = ts_malloc(24).cast::<u8>();
            assert_eq!(p as usize % 16, 0);
            for i in 0..24 {
                p.add(i).write(i as u8);
            }
            let q = ts_realloc(p.cast(), 4000).cast::<u8>();
            assert_eq!(q as usize % 16, 0);
            for i in 0..24 {
                assert_eq!(q.add(i).read(), i as u8);
            }
            mi::mi_free(q.cast());
            let z = ts_calloc(10, 8).cast::<u8>();
            assert!((0..80).all(|i| z.add(i).read() == 0));
            mi::mi_free(z.cast());
            mi::mi_free(std::ptr::null_mut());
            let r = ts_realloc(std::ptr::null_mut(), 8);
            mi::mi_free(r);
        }
        // A parse after installing allocates and frees with mimalloc.
        let text = "model A Real x; end A;";
        let p = crate::parse(causa_base::FileId(0), text);
        assert!(p.diagnostics.is_empty());
    }
}
