"""Plain-numpy model modules written by tools/ukgen/dynamics/derive.py; do not edit them."""
