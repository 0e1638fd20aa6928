"""The firmware patch's pure-C parts, built for this machine by ``make setup`` (cf_firmware_patch's
``make host``) and loaded with ctypes: the SNN link's freshness and fallback state machine
(``link_state``) and the link-loss landing rule (``failsafe``); ``loader`` checks each library's struct
sizes against its Python mirror."""
