"""Hardware I/O: serial link and protocol codec for the two ESP32 boards (later issue)."""
