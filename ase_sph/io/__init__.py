"""Reading and writing particle sets (one module a format, plus atomic writes)."""
