<?xml version="1.0" encoding="UTF-8"?>
<additional>
    <route id="r0" edges="e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24 e0 e1 e2 e3 e4 e5 e6 e7 e8 e9 e10 e11 e12 e13 e14 e15 e16 e17 e18 e19 e20 e21 e22 e23 e24"/>
    <rerouter id="rr_0" edges="e0">
        <interval begin="0" end="1e9">
            <routeProbReroute id="r0" probability="1"/>
        </interval>
    </rerouter>
</additional>
