"""Hardware abstraction: transport interfaces and one protocol per device kind. No
implementation; imports nothing of the project.
"""
