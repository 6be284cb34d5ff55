"""The closed core (six CPGs + receptors + gland) fed a recorded contact sequence is deterministic."""
import numpy as np
import pytest

from hexapod_hormone.core.config import Config
from hexapod_hormone.core.controller import Controller


def record(mechanism, contacts):
    controller = Controller(Config(mechanism=mechanism))
    outs = [controller.step(c) for c in contacts]
    return np.array([np.concatenate([o.targets.ravel(), o.frequency_inputs,
                                     [o.concentration, o.stimulus, o.binding]]) for o in outs])


@pytest.mark.parametrize('mechanism', ['ahm', 'iahm', 'tripod'])
def test_same_contacts_twice_give_identical_outputs(mechanism):
    contacts = np.random.default_rng(1).random((400, 6)) * 30
    first, second = record(mechanism, contacts), record(mechanism, contacts)
    assert np.array_equal(first, second)
    assert np.array_equal(record(mechanism, contacts[:200]), first[:200])


def test_reset_restarts_the_controller_exactly():
    contacts = np.random.default_rng(2).random((150, 6)) * 30
    controller = Controller(Config())
    first = [controller.step(c).targets for c in contacts]
    controller.reset()
    second = [controller.step(c).targets for c in contacts]
    assert np.array_equal(np.array(first), np.array(second))
