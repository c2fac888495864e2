"""The local viewer: its bounded server and its page."""

