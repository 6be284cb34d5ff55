"""Idle CPUs that poll instead of halting while the lock-step simulator runs (``cpu_idle_poll``).

Every control step of the lock-step graph passes through about 40 message deliveries between the
nine processes, and each wakes a process that was waiting. Where an idle CPU halts at once, as a
KVM guest's vCPU does under the ``haltpoll`` cpuidle driver (it then leaves the guest), each
wake-up first waits until the host runs that vCPU again. A Linux PM QoS CPU latency request of
0 us (``/dev/cpu_dma_latency``, as ``cyclictest`` makes) keeps idle CPUs polling instead, so a
wake-up is immediate, at the price of the idle CPU time burnt meanwhile. The request is
machine-wide, the kernel honours it while the file stays open and drops it when the process ends
however it ends, and making it needs root (or a udev rule granting the device).

``cpu_idle_poll``: ``auto`` (default) requests it only where the cpuidle driver is ``haltpoll``;
``always`` wherever the device can be written (on bare metal polling cores cost power and can cost the
busy core its turbo headroom); ``never`` never. Real-time mode never requests it: it idles most of
each period.
"""
import os
import struct

DEVICE = '/dev/cpu_dma_latency'
CPUIDLE_DRIVER = '/sys/devices/system/cpu/cpuidle/current_driver'
NO_LIMIT_US = 2_000_000_000      # what the device reads while no request is held (the kernel's default)


def cpuidle_driver(path=CPUIDLE_DRIVER):
    """The cpuidle driver's name ('haltpoll', 'intel_idle', ...), or '' where there is none to read."""
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return ''


def wanted(config, driver):
    """(whether the simulator should request polling idle CPUs, why not) for ``config`` on a host
    whose cpuidle driver is ``driver``."""
    if config.timing != 'lockstep':
        return False, 'real-time mode'
    if config.cpu_idle_poll == 'never':
        return False, 'cpu_idle_poll is never'
    if config.cpu_idle_poll == 'auto' and driver != 'haltpoll':
        return False, (f'cpu_idle_poll auto, and the cpuidle driver is {driver or "not known"}, not haltpoll '
                       '(idle CPUs do not halt at once here)')
    return True, ''


class IdlePollRequest:
    """Hold a CPU latency request of 0 us until :meth:`release`; ``held`` says whether the kernel
    took it, ``problem`` why not."""

    def __init__(self, device=DEVICE):
        self.device, self.fd, self.problem = device, None, ''
        fd = None
        try:
            fd = os.open(device, os.O_WRONLY | os.O_CLOEXEC)
            os.write(fd, struct.pack('=i', 0))       # the kernel reads a binary s32 (or a hex string)
        except OSError as exc:
            if fd is not None:
                os.close(fd)
            self.problem = f'{device}: {exc.strerror}'
            return
        self.fd = fd

    @property
    def held(self):
        return self.fd is not None

    def release(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def current_limit(device=DEVICE):
    """The kernel's effective CPU latency limit in us, the minimum over all requests (NO_LIMIT_US if
    there is none), or None if the device cannot be read (it needs root)."""
    try:
        with open(device, 'rb') as f:
            return struct.unpack('=i', f.read(4))[0]
    except (OSError, struct.error):
        return None
