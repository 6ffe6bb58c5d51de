"""The HTTP and WebSocket API over the sessions."""
