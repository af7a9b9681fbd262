"""tesac subpackage."""
