"""What a chunk of steps returns: why the kernel handed control back to Python."""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Status of a chunk. Below 10 the run may go on (after draining a buffer); from 10 on a
    runtime guard fired and the state in memory is the faulty one."""

    END = 0
    OBS_FULL = 1
    FRAMES_FULL = 2
    EVENTS_FULL = 3
    STOP_TEMPERATURE = 4
    CONTACTS_FULL = 5
    FAULT_NONFINITE = 10
    FAULT_OUTSIDE = 11
    FAULT_KE_JUMP = 12
    FAULT_REFEED = 13

    @property
    def is_fault(self) -> bool:
        return self >= Status.FAULT_NONFINITE

    @property
    def is_buffer_full(self) -> bool:
        return self in (Status.OBS_FULL, Status.FRAMES_FULL, Status.EVENTS_FULL,
                        Status.CONTACTS_FULL)

    @property
    def description(self) -> str:
        return _DESCRIPTION[self]

    @property
    def advice(self) -> str:
        """What a user can change when this fault stops a run."""
        return _ADVICE.get(self, "")


_DESCRIPTION = {
    Status.END: "end", Status.OBS_FULL: "observables buffer full",
    Status.FRAMES_FULL: "frame buffer full", Status.EVENTS_FULL: "event log full",
    Status.STOP_TEMPERATURE: "temperature target reached",
    Status.CONTACTS_FULL: "contact tables pending (not a kernel status)",
    Status.FAULT_NONFINITE: "non-finite position or velocity",
    Status.FAULT_OUTSIDE: "grain outside the box", Status.FAULT_KE_JUMP: "kinetic-energy jump",
    Status.FAULT_REFEED: "no free spot to re-feed a grain",
}
_ADVICE = {
    Status.FAULT_NONFINITE: "lower dynamics.dt or turn on dynamics.adaptive",
    Status.FAULT_OUTSIDE: "lower dynamics.dt (a grain crossed the box in one step)",
    Status.FAULT_KE_JUMP: "lower dynamics.dt, turn on dynamics.adaptive, or raise "
                          "guards.ke_jump_factor if the heating is physical",
    Status.FAULT_REFEED: "the silo is full to the top, or a sink's source is full; lower "
                         "system.n_particles or enlarge the source",
}

# Plain integers for the jitted code (numba compiles them as constants).
END, OBS_FULL, FRAMES_FULL, EVENTS_FULL, STOP_TEMPERATURE = 0, 1, 2, 3, 4
FAULT_NONFINITE, FAULT_OUTSIDE, FAULT_KE_JUMP, FAULT_REFEED = 10, 11, 12, 13
