"""The parts of the scenario schema, one module per concern.

``hybrid_systems.config`` is the schema's one public face: it re-exports
every class here beside the root ``Scenario``. Import from there.
"""
