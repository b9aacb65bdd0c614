// SPDX-License-Identifier: BSD-3-Clause
// Allocator settings for programs that build maps: for main(), never for library code.
#pragma once

namespace ndtkit {

/// Keeps glibc's malloc from handing large freed blocks back to the kernel: blocks up to 32 MB
/// come from the heap instead of their own mmap, and the heap is not trimmed. The map builders'
/// hash tables grow by doubling; with the defaults every regrown table was a fresh mapping whose
/// pages fault in again, a fifth of an EA-NDT build's time (docs/eandt.md). The cost is a higher
/// peak RSS (+17 % there). Call once at the start of main(); without glibc it does nothing.
void retain_freed_memory();

}  // namespace ndtkit
