// The memory a run may use, and the check that a scene's N fits in it before an engine
// allocates: an N too large for the machine used to end as "std::bad_alloc" (under a ulimit)
// or as the kernel's OOM kill, which says nothing at all.
#pragma once

namespace granular_langevin::core {

// Bytes this process may still take: the smallest of physical memory, the room under the
// memory.max of its own cgroup and those above it (v2; v1's limit_in_bytes at the root), and
// the address-space ulimit (RLIMIT_AS) less the address space it holds now [bytes].
double memory_limit_bytes();

// Throws SceneError naming N and the largest N that fits when N particles at bytes_each would
// need more than limit_bytes. `what` names them ("2D disks").
void require_memory(long N, double bytes_each, const char* what, double limit_bytes = memory_limit_bytes());

}  // namespace granular_langevin::core
