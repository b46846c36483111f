"""AR intents and feedback (thesis §4.1.2): the headset protocol (PROTOCOL.md), the bridge
(UDP and WebSocket), its sources (live, replay, synthetic) and the browser panel."""
