"""A CPU wake-up latency request (Linux PM QoS, ``/dev/cpu_dma_latency``) that the lock-step
simulator holds while it runs.

Every control step of the lock-step graph passes through about 40 message deliveries between the
nine processes, and each wakes a process that was waiting. Where an idle CPU halts (above all a
virtual machine's vCPU, which then leaves the guest), each of those wake-ups waits for the CPU to
be woken. With a request of 0 us the kernel keeps idle CPUs polling instead, so a wake-up is
immediate (the standard real-time tuning; ``cyclictest`` does the same). The kernel honours the
request while the file stays open and drops it when the process ends, however it ends. Writing the
device needs root (or a udev rule granting it); without that nothing changes but the speed.
"""
import os
import struct

DEVICE = '/dev/cpu_dma_latency'


class WakeupLatency:
    """Hold a request for at most ``microseconds`` of CPU wake-up latency (negative: none) until
    :meth:`release`. ``held`` says whether the kernel took it; ``problem`` says why not."""

    def __init__(self, microseconds, device=DEVICE):
        self.microseconds, self.device = microseconds, device
        self.fd, self.problem = None, ''
        if microseconds < 0:
            self.problem = 'not requested (cpu_wakeup_latency_us < 0)'
            return
        try:
            fd = os.open(device, os.O_WRONLY | os.O_CLOEXEC)
        except OSError as exc:
            self.problem = f'{device}: {exc.strerror}'
            return
        try:
            os.write(fd, struct.pack('=i', microseconds))
        except OSError as exc:
            os.close(fd)
            self.problem = f'{device}: {exc.strerror}'
            return
        self.fd = fd

    @property
    def held(self):
        return self.fd is not None

    def describe(self):
        """One line for the log: what is held, or why nothing is."""
        if self.held:
            return (f'holding a CPU wake-up latency request of {self.microseconds} us ({self.device}) while '
                    'lock-step runs: idle CPUs poll instead of halting')
        return (f'no CPU wake-up latency request: {self.problem}; where idle CPUs halt (virtual machines) '
                'lock-step runs slower')

    def release(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def current(device=DEVICE):
    """The kernel's effective CPU wake-up latency limit in us (reading the device), or None if it
    cannot be read (it needs root)."""
    try:
        with open(device, 'rb') as f:
            return struct.unpack('=i', f.read(4))[0]
    except (OSError, struct.error):
        return None
