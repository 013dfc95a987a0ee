"""For users' own HIL tests: the bench as a keyword API (`hil.testing.bench`) and a pytest plugin
(`hil.testing.pytest_plugin`, entry point `pytest11`) that gives it as the `hil_bench` fixture."""
