<?xml version="1.0"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.0" version="1.0" date="2026-12-21" time="09:30:00">
  <Units>
    <Imperial areaUnit="squareFoot" linearUnit="USSurveyFoot" volumeUnit="cubicYard" temperatureUnit="fahrenheit"
        pressureUnit="inHG" angularUnit="decimal degrees" directionUnit="decimal degrees"/>
  </Units>
  <CgPoints>
    <CgPoint name="101" code="CP" desc="IRON ROD">  1000000.000   2000000.000   500.000 </CgPoint>
    <CgPoint name="102" code="CP" desc="MAG NAIL">1000393.700 2000000.000 503.937</CgPoint>
    <CgPoint name="103" code="CP" desc="PK NAIL">
      1000000.000 2000393.700 496.063
    </CgPoint>
  </CgPoints>
</LandXML>
