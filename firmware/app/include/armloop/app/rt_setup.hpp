// Real-time process set-up for the loop thread: memory locking, SCHED_FIFO
// and CPU pinning. Set-up only; each throws std::runtime_error naming the
// call, the errno text and the capability that is usually missing.
#pragma once

namespace armloop::app {

// mlockall(MCL_CURRENT | MCL_FUTURE) and pre-faults `stack_bytes` of stack,
// so the loop never takes a page fault on memory it already owns.
void lock_memory(unsigned stack_bytes = 256 * 1024);

// SCHED_FIFO at `priority` (1..99) for the calling thread.
void use_fifo_scheduling(int priority);

// Pins the calling thread to one CPU.
void pin_to_cpu(int cpu);

}  // namespace armloop::app
