<?xml version="1.0" encoding="UTF-8"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
    date="2026-12-21" time="09:30:00" version="1.2" language="English" readOnly="false">
  <Units>
    <Metric areaUnit="squareMeter" linearUnit="meter" volumeUnit="cubicMeter" temperatureUnit="celsius"
        pressureUnit="HPA" angularUnit="decimal degrees" directionUnit="decimal degrees"/>
  </Units>
  <CoordinateSystem name="WGS 84 / UTM zone 32N" epsgCode="32632" horizontalDatum="WGS84"/>
  <Project name="Facade survey"/>
  <Application name="hand written" version="1"/>
  <CgPoints name="All points">
    <CgPoint name="GCP1" code="GCP" desc="target on wall">5402011.512 512301.254 412.752</CgPoint>
    <CgPoint name="GCP2" code="GCP">5402080.125 512350.250 415.500</CgPoint>
    <CgPoint oID="7" code="GCP">5402100.000 512280.500 409.250</CgPoint>
    <CgPoint name="B1" code="BND" desc="boundary stone, no height">5402000.000 512400.000</CgPoint>
    <CgPoints name="Control">
      <CgPoint name="GCP4" pntSurv="control">5402055.875 512330.125 420.125</CgPoint>
      <CgPoint pntRef="GCP1"/>
    </CgPoints>
    <CgPoint name="GCP2-again" pntRef="GCP2" desc="same target, second name"/>
  </CgPoints>
</LandXML>
