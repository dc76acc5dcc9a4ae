# Fixed-point C code generation: design, bit-exact model, rendering, build/verify, A2L, DBC, manifest.
"""From controllers and maps to ECU C code that is verified bit for bit.

Entry points for other stages:

* :func:`dyncal_gen.codegen.pipeline.generate` (``dyncal codegen``) with
  :class:`~dyncal_gen.codegen.pipeline.CodegenSettings`;
* :class:`dyncal_gen.codegen.ecu_lib.EcuLibrary`: a generated ``libdyncal_ecu_<set>.so``
  behind ``init()`` / ``step(dict) -> dict``, like the float references;
* :func:`dyncal_gen.codegen.fixpt.io_scaling`: the raw <-> physical scaling of every signal
  (shared by the C ABI, the DBC and the A2L);
* :func:`dyncal_gen.codegen.dbc.can_messages` and :func:`~dyncal_gen.codegen.dbc.crc8_sae_j1850`:
  the SIL CAN layout and its CRC.
"""
