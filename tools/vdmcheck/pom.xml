<?xml version="1.0" encoding="UTF-8"?>
<!-- Fetches VDMCheck2 (the INTO-CPS FMI 2.0 static checker) and its dependencies from Maven
     Central: mvn -q -f tools/vdmcheck/pom.xml dependency:copy-dependencies
                  -DoutputDirectory=tools/vdmcheck/lib -->
<project xmlns="http://maven.apache.org/POM/4.0.0">
  <modelVersion>4.0.0</modelVersion>
  <groupId>isofmu</groupId>
  <artifactId>vdmcheck-runner</artifactId>
  <version>1</version>
  <packaging>pom</packaging>
  <dependencies>
    <dependency>
      <groupId>org.into-cps.vdmcheck.fmi2</groupId>
      <artifactId>vdmcheck2</artifactId>
      <version>1.1.3</version>
    </dependency>
  </dependencies>
</project>
