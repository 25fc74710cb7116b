//! The RGB buffer a figure is drawn into, in memory that is cheap to touch for the
//! first time.
//!
//! A figure's buffer is fresh memory, and the white background is the first write to
//! every byte of it. In 4 KiB pages that is one page fault per page — 844 for the
//! 1280 × 900 AEC figure, half of all the faults of `eccentric run` on that scenario,
//! at about 2.5 µs each on a virtual machine. On Linux a buffer of 1 MiB or more is
//! therefore mapped in whole 2 MiB pages with the kernel asked for transparent huge
//! pages (`MADV_HUGEPAGE`; Linux 6.7 and later place a mapping of whole huge pages on a
//! huge-page boundary), which fault once per 2 MiB. The kernel zeroes the rounded-up
//! tail too (under 2 MiB, a fraction of a millisecond). Where the advice is declined
//! (THP `never`, or an older kernel), the pages are ordinary ones and nothing else
//! changes; where the mapping itself fails, and on other systems, the buffer is a heap
//! vector.

/// A huge page on x86-64 and aarch64 (with 4 KiB base pages).
#[cfg(target_os = "linux")]
const HUGE_PAGE: usize = 2 << 20;

/// Buffers smaller than this are heap vectors: rounding them up to a huge page would
/// zero more than their faults cost.
#[cfg(target_os = "linux")]
const MAPPED_FROM: usize = 1 << 20;

/// Zeroed bytes for a picture, mapped or on the heap (see the module's doc).
pub(crate) enum Picture {
    #[cfg(target_os = "linux")]
    Mapped {
        map: memmap2::MmapMut,
        len: usize,
    },
    Heap(Vec<u8>),
}

impl Picture {
    /// `len` zeroed bytes.
    pub(crate) fn zeroed(len: usize) -> Picture {
        #[cfg(target_os = "linux")]
        if len >= MAPPED_FROM
            && let Some(rounded) = len.checked_next_multiple_of(HUGE_PAGE)
            && let Ok(map) = memmap2::MmapMut::map_anon(rounded)
        {
            // Advice only: declined, the pages are ordinary ones.
            let _ = map.advise(memmap2::Advice::HugePage);
            keep_the_heap_as_it_was(len);
            return Picture::Mapped { map, len };
        }
        Picture::Heap(vec![0; len])
    }

    /// Whether the bytes are a mapping of their own (for tests).
    #[cfg(test)]
    fn is_mapped(&self) -> bool {
        !matches!(self, Picture::Heap(_))
    }
}

/// Allocates and frees `len` bytes of the heap without writing them, as the picture did
/// when it was a heap vector.
///
/// glibc's `malloc` serves a request above its mmap threshold (128 KiB at start) with a
/// mapping of its own, and when such a block is freed it raises the threshold to the
/// block's size (`mallopt(3)`, "dynamic mmap threshold"). A picture of 3.5 MB freed by
/// the heap was what raised it in a run: the traces' and the integrators' buffers were
/// then served, and reused after being freed, from the heap. Moved to a mapping of its
/// own, the picture no longer did, every later buffer above 128 KiB was a fresh mapping,
/// and `eccentric reproduce` took 64 to 75 thousand page faults instead of 55 thousand.
/// The block costs a mapping and its removal (glibc writes its header, one page); the
/// `black_box` keeps the compiler from removing an allocation nothing reads, which it
/// may. Other allocators are not asked.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_the_heap_as_it_was(len: usize) {
    drop(std::hint::black_box(Vec::<u8>::with_capacity(len)));
}

#[cfg(all(target_os = "linux", not(target_env = "gnu")))]
fn keep_the_heap_as_it_was(_: usize) {}

impl std::ops::Deref for Picture {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            #[cfg(target_os = "linux")]
            Picture::Mapped { map, len } => &map[..*len],
            Picture::Heap(v) => v,
        }
    }
}

impl std::ops::DerefMut for Picture {
    fn deref_mut(&mut self) -> &mut [u8] {
        match self {
            #[cfg(target_os = "linux")]
            Picture::Mapped { map, len } => &mut map[..*len],
            Picture::Heap(v) => v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_picture_is_the_asked_length_and_zeroed_wherever_it_lives() {
        let large = 1280 * 900 * 3;
        for len in [0, 3, 4096 * 3 + 1, (1 << 20) - 1, 1 << 20, large] {
            let mut p = Picture::zeroed(len);
            assert_eq!(p.len(), len);
            assert!(p.iter().all(|&b| b == 0), "{len} bytes zeroed");
            let mapped = cfg!(target_os = "linux") && len >= 1 << 20;
            assert_eq!(p.is_mapped(), mapped, "{len} bytes");
            // Writable to the last byte, and no further than asked.
            if let Some(last) = p.last_mut() {
                *last = 7;
            }
            assert_eq!(p.get(len), None);
        }
    }
}
