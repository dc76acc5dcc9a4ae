# Fixed-point C code generation: design, bit-exact model, rendering, build/verify, A2L, DBC, manifest.
"""From controllers and maps to ECU C code that is verified bit for bit.

Entry point for other stages: :func:`dyncal_gen.codegen.pipeline.generate`.
"""
