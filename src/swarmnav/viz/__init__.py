"""Seeing a run: figures (matplotlib), the offline viewer page (Plotly), animations (MP4/GIF)."""
