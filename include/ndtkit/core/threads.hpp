// SPDX-License-Identifier: BSD-3-Clause
// The one bound on configured thread counts.
#pragma once

namespace ndtkit {

/// Largest thread count a configuration accepts. TBB crashed creating an arena of 100 000 threads
/// (measured: `registration.num_threads: 100000` was a segfault); 1024 is above any machine
/// this toolkit targets.
inline constexpr int kMaxThreads = 1024;

/// 1 <= n <= kMaxThreads.
inline bool valid_thread_count(int n) { return n >= 1 && n <= kMaxThreads; }

}  // namespace ndtkit
