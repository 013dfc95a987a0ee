"""The HIL bench around the plant and the firmware, and the `shuttle-hil` command.

- `hil.bench`: what runs on the bus: the plant's and the VCU's CAN nodes, frames, clocks, logs, timing, replay;
- `hil.ecu`: the controllers under test: the Python firmware model, the C VCU built for the host, target checks;
- `hil.faults`: fault injection on each node's bus, and the campaign that judges the VCU under it;
- `hil.report`: tables, figures and the HTML report;
- `hil.cli`: the command, one module per verb.

Imports run one way: cli -> report, faults -> bench, ecu -> plant, dbc, firmware_model (tests/test_layout.py).
"""
