# Software-in-the-loop ECU simulator over CAN: driver, ECU and plant nodes.
"""SIL ECU simulator (see ../shared/ARCHITECTURE.md, "SIL over CAN").

Modules arrive with the SIL stage: bus, codec (DBC, E2E), ecu node, plant node,
driver node and the run loop.
"""
