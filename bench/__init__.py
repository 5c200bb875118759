"""The speed harnesses behind ``rlpr-lab bench``: simulator, training, web, frames, soak, churn.

Each module measures one kind of figure (:mod:`bench.simulator`: compiled steps/s and the
machine's pace; :mod:`bench.training`; :mod:`bench.step_profile` with
:mod:`bench.step_recording` and :mod:`bench.step_stages`: where a training step's time goes;
:mod:`bench.web`, :mod:`bench.browser` and
:mod:`bench.clients`: frames/s and latency through real clients; :mod:`bench.frames`,
:mod:`bench.soak`, :mod:`bench.churn`), and :mod:`bench.command` registers the ``bench``
command group with the CLI through an entry point.

May import everything below it (``sim``, ``rlpr``, ``repro``, ``app``) and the test extras
(``httpx``, ``playwright``); nothing imports ``bench``: it is measured, never measured with.
"""
