"""colregs subpackage."""
