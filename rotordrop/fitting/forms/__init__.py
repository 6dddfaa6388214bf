"""Generic force-law forms beyond the catalog (docs/forms.md)."""
