"""Control: the controller, actuator and sensor models (``controller``) and the closed
loop (``servo``, its compiled path ``_fast_servo``)."""
