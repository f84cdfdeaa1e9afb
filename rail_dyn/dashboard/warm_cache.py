"""``panel serve --setup`` script (``make serve`` and the browser tests): load or compile the
soil kernel and fill the shared cache for the default site before the server accepts sessions.

No Panel object is created here. ``--warm`` would run app.py outside a session, after which
Panel served its stylesheets from the CDN (a failed request on a closed network).

Then the heap of the start-up (the libraries, the compiled kernels, the warmed cache) is moved
out of the garbage collector's full passes, and the full passes of what sessions make are run
at idle time (:mod:`rail_dyn.dashboard.heap`).

``kill -USR1 <server pid>`` prints every thread's Python stack to the server's stderr
(``faulthandler``): what a hung computation waits for, without stopping the server (the
browser tests ask for it when one of them fails).
"""

import faulthandler
import signal

from rail_dyn.dashboard.app import warm
from rail_dyn.dashboard.heap import HEAP, freeze_startup_heap

faulthandler.register(signal.SIGUSR1, all_threads=True)
warm()
freeze_startup_heap()
HEAP.start()
