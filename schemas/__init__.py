"""polypat data schemas: the USD schema (schema.usda and its generated files) and config JSON schemas."""
